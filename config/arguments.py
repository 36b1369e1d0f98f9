"""Argparse types for the command lines (benchmarks, data generation, training): a value no run can use is refused first.

The seed and minutes take the ranges of `session.seed` and `session.max_minutes`, so an option refuses
what the config key would. Without them `--scenes 0` ran nothing and wrote an empty table over the
committed one, and a negative seed failed only inside the first episode. Output paths are checked before
the run too: a results file in a folder that does not exist failed only when the table was written, after
the whole run.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
from pathlib import Path

from config.schema import SessionConfig


def _session_range(name: str) -> tuple:
    """The range config gives `session.<name>`, so an option and the config key refuse the same values."""
    (rules,) = [f.metadata for f in dataclasses.fields(SessionConfig) if f.name == name]
    return rules["min"], rules["max"]


_SEEDS = _session_range("seed")
_MINUTES = _session_range("max_minutes")


def count(text: str) -> int:
    """How many of something to run: a whole number of at least 1."""
    return _whole(text, least=1)


def count_or_none(text: str) -> int:
    """How many of an optional extra to run: a whole number of at least 0 (0 runs none)."""
    return _whole(text, least=0)


def seed(text: str) -> int:
    """A scene's seed, in the range `session.seed` takes."""
    lo, hi = _SEEDS
    value = _whole(text, least=lo)
    if value > hi:
        raise argparse.ArgumentTypeError(f"a seed is at most {hi}, got {text!r}")
    return value


def minutes(text: str) -> float:
    """A session's cap in minutes, in the range `session.max_minutes` takes."""
    lo, hi = _MINUTES
    value = _finite(text, "number of minutes")
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"expected minutes in [{lo}, {hi}], got {text!r}")
    return value


def wall_minutes(text: str) -> float:
    """A wall-clock limit in minutes: any finite time above 0."""
    value = _finite(text, "number of minutes")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected minutes above 0, got {text!r}")
    return value


def positive(text: str) -> float:
    """A finite number above 0 (a learning rate, a length)."""
    value = _finite(text, "number")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number above 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    """A finite number, 0 or more (a thickness)."""
    value = _finite(text, "number")
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a finite number, 0 or more, got {text!r}")
    return value


def output_file(text: str) -> Path:
    """A file a run writes (a table, rows appended as episodes end): its folder must exist and take writes now."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder; expected a file to write")
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r}: the folder {str(path.parent)!r} does not exist")
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise argparse.ArgumentTypeError(f"{text!r} cannot be written")
    return path


def output_folder(text: str) -> Path:
    """A folder a run writes into, made if missing: refused if it is a file or could not be made."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file; expected a folder")
    existing = next(p for p in (path, *path.absolute().parents) if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text!r} cannot be written: {str(existing)!r} is not a folder that takes writes")
    return path


def _finite(text: str, what: str) -> float:
    value = _parsed(text, float, what)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite {what}, got {text!r}")
    return value


def _whole(text: str, least: int) -> int:
    value = _parsed(text, int, "whole number")
    if value < least:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least {least}, got {text!r}")
    return value


def _parsed(text: str, kind: type, what: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a {what}, got {text!r}") from None
