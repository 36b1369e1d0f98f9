"""Manipulation primitives as validated plans in workspace coordinates, executed through `hardware`."""
