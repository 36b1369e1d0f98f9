# The untangling benchmark's scenes, by set. Rules may be chosen and tuned on `development` (every
# seed any session has looked at so far). `test` is run once per system whenever a headline figure
# changes and never used to choose anything; BENCHMARKS.md reports it first.
development:
  first: 2000
  count: 15
test:
  first: 3000
  count: 30
