"""Named tree factories: a session picks its tree by name (command line or config).

A factory is `create_<name>_tree(config) -> root behaviour`; registering it here is all a new job
(knot tying, inspection) needs to be runnable by `app/main.py --tree NAME`.
"""
from __future__ import annotations

from typing import Callable

import py_trees

from config import AppConfig
from behaviours.trees.untangle import create_untangle_tree

TreeFactory = Callable[[AppConfig], py_trees.behaviour.Behaviour]

TREE_FACTORIES: dict[str, TreeFactory] = {
    "untangle": create_untangle_tree,
}


def create_tree(name: str, config: AppConfig) -> py_trees.behaviour.Behaviour:
    if name not in TREE_FACTORIES:
        raise ValueError(f"unknown tree {name!r}; available trees: {', '.join(sorted(TREE_FACTORIES))}")
    return TREE_FACTORIES[name](config)
