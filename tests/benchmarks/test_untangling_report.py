"""The untangling report counts knots the way the paper does: a D3 cable holds two."""
from benchmarks.untangling import Episode, summand_count, table


def _episode(seed: int, outcome: str, knots: int, knots_left: int | None, machine: str | None = None) -> Episode:
    return Episode("ours", "D3", seed, 15.0, outcome, "success", 20, knots, 3.0, 100.0, {}, knots_left=knots_left, machine=machine)


def test_summands_of_a_composite_closure_are_counted():
    assert [summand_count(name) for name in ("0_1", "6_3", "3_1#6_3")] == [0, 1, 2]


def test_a_two_knot_episode_that_untied_one_knot_counts_as_a_knot_untied():
    runs = [_episode(1, "success", 2, 0), _episode(2, "not_untied", 2, 1), _episode(3, "not_untied", 2, 2)]
    row = table(runs, ["D3"]).splitlines()[2].split(" | ")
    assert row[2:7] == ["1/3", "0", "0", "2", "2/3"]
    assert row[8] == "1.5"  # 3.0 robot minutes over the success's two knots


def test_a_two_knot_episode_without_a_recorded_knot_type_is_left_out_of_the_count():
    runs = [_episode(1, "not_untied", 2, None), _episode(2, "not_untied", 2, 1)]
    assert table(runs, ["D3"]).splitlines()[2].split(" | ")[6] == "1 of 1 known"


def test_each_row_says_which_machine_its_runs_came_from():
    runs = [_episode(1, "success", 2, 0, "AMD EPYC"), _episode(2, "success", 2, 0, "AMD EPYC"), _episode(3, "success", 2, 0)]
    assert table(runs[:2], ["D3"]).splitlines()[2].split(" | ")[-1] == "AMD EPYC |"
    assert table(runs, ["D3"]).splitlines()[2].split(" | ")[-1] == "AMD EPYC: 2, not recorded: 1 |"
