"""The benchmarks' option types refuse a count, seed or time no run can use, before anything runs."""

from __future__ import annotations

import argparse

import pytest

from config import arguments


@pytest.mark.parametrize(
    "kind, text, rule",
    [
        (arguments.count, "0", "at least 1"),
        (arguments.count, "2.5", "whole number"),
        (arguments.count_or_none, "-1", "at least 0"),
        (arguments.seed, "-3", "at least 0"),
        (arguments.seed, "2147483648", "at most 2147483647"),
        (arguments.minutes, "nan", "finite"),
        (arguments.minutes, "0", "[0.01, 600.0]"),
        (arguments.minutes, "six", "number of minutes"),
        (arguments.wall_minutes, "0", "above 0"),
        (arguments.wall_minutes, "inf", "finite"),
    ],
)
def test_a_value_no_run_can_use_is_refused_with_the_rule(kind, text, rule):
    with pytest.raises(argparse.ArgumentTypeError, match=repr(text)) as caught:
        kind(text)
    assert rule in str(caught.value)


def test_values_a_run_can_use_pass_through():
    assert (arguments.count("3"), arguments.count_or_none("0"), arguments.seed("2147483647"), arguments.minutes("6")) == (
        3,
        0,
        2**31 - 1,
        6.0,
    )


def test_an_output_file_needs_a_folder_that_exists_and_is_not_itself_a_folder(tmp_path):
    assert arguments.output_file(str(tmp_path / "table.md")) == tmp_path / "table.md"
    with pytest.raises(argparse.ArgumentTypeError, match="the folder .*missing.* does not exist"):
        arguments.output_file(str(tmp_path / "missing" / "table.md"))
    with pytest.raises(argparse.ArgumentTypeError, match="is a folder; expected a file to write"):
        arguments.output_file(str(tmp_path))


def test_an_output_folder_may_be_made_but_not_under_a_file(tmp_path):
    assert arguments.output_folder(str(tmp_path / "new" / "runs")) == tmp_path / "new" / "runs"
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="is a file; expected a folder"):
        arguments.output_folder(str(tmp_path / "notes.txt"))
    with pytest.raises(argparse.ArgumentTypeError, match="notes.txt.* is not a folder that takes writes"):
        arguments.output_folder(str(tmp_path / "notes.txt" / "runs"))
