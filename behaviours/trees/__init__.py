"""Named tree factories: a session picks its tree by name (command line or config).

A factory is `create_<name>_tree(config) -> root behaviour`; registering it here is all a new job
(knot tying, inspection) needs to be runnable by `app/main.py --tree NAME`. `handloom` is the
paper's untangling flowchart alone (the baseline); `untangle` is ours, built on it. A name that is a
tree file (`.xml`, BehaviorTree.CPP's format) is built from the file instead (`from_xml`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import py_trees

from behaviours.trees.from_xml import load_tree_file
from behaviours.trees.handloom import create_handloom_tree
from behaviours.trees.inspect import create_inspect_tree
from behaviours.trees.tie_knot import create_tie_knot_tree
from behaviours.trees.untangle import create_untangle_tree
from config import AppConfig

TreeFactory = Callable[[AppConfig], py_trees.behaviour.Behaviour]

TREE_FACTORIES: dict[str, TreeFactory] = {
    "handloom": create_handloom_tree,
    "inspect": create_inspect_tree,
    "tie-knot": create_tie_knot_tree,
    "untangle": create_untangle_tree,
}


def is_tree_file(name: str) -> bool:
    """`name` is a tree file to build from, not a registered tree: it ends with .xml or names a file."""
    return name not in TREE_FACTORIES and (name.endswith(".xml") or Path(name).is_file())


def create_tree(name: str, config: AppConfig) -> py_trees.behaviour.Behaviour:
    """The registered tree `name`, or the tree in the file `name` (a bad file raises `from_xml.TreeFileError`)."""
    if is_tree_file(name):
        return load_tree_file(name, config)
    if name not in TREE_FACTORIES:
        raise ValueError(f"unknown tree {name!r}; available trees: {', '.join(sorted(TREE_FACTORIES))}, or a tree file (.xml)")
    return TREE_FACTORIES[name](config)
