"""The benchmark figures: intervals that hold at the extremes, curves that count what they say."""

import pytest

from benchmarks.report import plot_untangled_by_minute, untangled_by_minute, wilson_interval


def test_the_wilson_interval_matches_its_textbook_values_and_stays_inside_zero_one():
    low, high = wilson_interval(14, 15)
    assert (round(low, 3), round(high, 3)) == (0.702, 0.988)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == pytest.approx(1.0)
    assert wilson_interval(10, 10)[0] == pytest.approx(0.722, abs=1e-3)


def test_a_rate_without_trials_or_with_too_many_successes_is_refused():
    with pytest.raises(ValueError, match="at least one trial"):
        wilson_interval(0, 0)
    with pytest.raises(ValueError, match="0..3"):
        wilson_interval(4, 3)


def test_the_curve_counts_successes_ended_by_each_minute():
    assert untangled_by_minute([1.0, 2.5, 9.0], episodes=4, minutes=[0.5, 1.0, 3.0, 15.0]) == [0.0, 0.25, 0.5, 0.75]


def test_the_plot_is_written(tmp_path):
    path = plot_untangled_by_minute({"D1": {"untangle": ([1.0, 2.0], 3)}, "D2": {"untangle": ([], 2)}}, 15.0, tmp_path / "curves.png")
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
