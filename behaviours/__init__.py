"""py_trees behaviours and the named tree factories (untangling, knot tying, inspection)."""
