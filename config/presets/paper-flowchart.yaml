# The paper's flowchart and knot rule alone (tree `handloom`), with our perception (the learned
# tracer): what our rules add over the paper's decisions, on the same perception.
session:
  tree: handloom
