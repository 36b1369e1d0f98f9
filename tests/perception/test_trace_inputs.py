"""Bad arguments to trace() and estimate() get one TraceInputError naming them, before any work (issue 26)."""

from __future__ import annotations

import numpy as np
import pytest

import perception.state as state_module
import perception.tracing as tracing
from perception.state import estimate
from perception.tracing import TraceInputError, trace

SHAPE_HW = (120, 160)


@pytest.fixture
def image() -> np.ndarray:
    """A bright horizontal cable on a dark table: a valid input for every check here."""
    picture = np.full(SHAPE_HW, 20, np.uint8)
    picture[58:63, 20:140] = 200
    return picture


def _float_with(value: float) -> np.ndarray:
    picture = np.zeros(SHAPE_HW, np.float32)
    picture[5, 5] = value
    return picture


BAD_IMAGES = [
    pytest.param([[0, 1], [2, 3]], "image must be a numpy array, got list", id="a list"),
    pytest.param(np.zeros(160, np.uint8), r"image shape must be H x W .* got \(160,\)", id="1-D"),
    pytest.param(np.zeros((2, *SHAPE_HW), np.uint8).T, r"image shape must be H x W .* got \(160, 120, 2\)", id="2 channels"),
    pytest.param(np.zeros((1, 1, *SHAPE_HW), np.uint8), r"image shape must be H x W .* got \(1, 1, 120, 160\)", id="4-D"),
    pytest.param(np.zeros((0, 160), np.uint8), r"image is empty \(shape \(0, 160\)\)", id="no rows"),
    pytest.param(np.zeros((0, 0, 3), np.uint8), "image is empty", id="empty colour"),
    pytest.param(np.zeros(SHAPE_HW, np.float32), "image dtype must be uint8, got float32", id="float"),
    pytest.param(np.zeros(SHAPE_HW, np.uint16), "image dtype must be uint8, got uint16", id="16-bit"),
    pytest.param(np.zeros(SHAPE_HW, bool), "image dtype must be uint8, got bool", id="a mask"),
    pytest.param(_float_with(np.nan), "image dtype must be uint8, got float32 with non-finite values", id="NaN"),
    pytest.param(_float_with(np.inf), "non-finite values", id="inf"),
]


@pytest.mark.parametrize(("bad", "message"), BAD_IMAGES)
def test_trace_names_a_bad_image(bad, message):
    with pytest.raises(TraceInputError, match=message):
        trace(bad, (30.0, 60.0), method="analytic")


@pytest.mark.parametrize(("bad", "message"), BAD_IMAGES)
def test_estimate_names_a_bad_image_before_its_depth_check(bad, message):
    depth_of_another_shape = np.ones((3, 3), np.float32)
    with pytest.raises(TraceInputError, match=message):
        estimate(bad, (30.0, 60.0), method="analytic", depth_m=depth_of_another_shape)


BAD_STARTS = [
    pytest.param((np.nan, 60.0), r"start_xy must be two finite numbers \(x, y\), got \(nan, 60.0\)", id="NaN"),
    pytest.param((30.0, np.inf), "start_xy must be two finite numbers", id="inf"),
    pytest.param((30.0, 60.0, 1.0), "start_xy must be two finite numbers", id="three numbers"),
    pytest.param((), "start_xy must be two finite numbers", id="nothing"),
    pytest.param("30,60", "start_xy must be two finite numbers", id="a string"),
    pytest.param(None, "start_xy must be two finite numbers", id="None"),
    pytest.param((-1.0, 60.0), r"start_xy \(-1, 60\) is outside the 160 x 120 image", id="left of it"),
    pytest.param((30.0, 120.0), r"start_xy \(30, 120\) is outside the 160 x 120 image", id="below it"),
    pytest.param((1e9, 60.0), "is outside the 160 x 120 image", id="far off"),
]


@pytest.mark.parametrize(("start", "message"), BAD_STARTS)
def test_trace_and_estimate_name_a_bad_start_point(image, start, message):
    with pytest.raises(TraceInputError, match=message):
        trace(image, start, method="analytic")
    with pytest.raises(TraceInputError, match=message):
        estimate(image, start, method="analytic")


BAD_RULES = [
    pytest.param({"step_px": 0}, "step_px must be a finite number of pixels above 0, got 0", id="no step"),
    pytest.param({"step_px": -12.0}, "step_px must be a finite number of pixels above 0", id="a step back"),
    pytest.param({"step_px": float("nan")}, "step_px must be a finite number of pixels above 0, got nan", id="NaN step"),
    pytest.param({"max_steps": 0}, "max_steps must be a whole number of at least 1, got 0", id="no steps"),
    pytest.param({"max_steps": 2.5}, "max_steps must be a whole number of at least 1, got 2.5", id="half a step"),
    pytest.param({"max_steps": True}, "max_steps must be a whole number of at least 1, got True", id="a flag"),
]


@pytest.mark.parametrize(("rule", "message"), BAD_RULES)
def test_trace_and_estimate_name_a_bad_step_rule_before_any_work(image, rule, message, monkeypatch):
    monkeypatch.setattr(tracing, "prepare", lambda *a, **k: pytest.fail("the image was prepared before the rules were checked"))
    with pytest.raises(TraceInputError, match=message):
        trace(image, (30.0, 60.0), method="analytic", **rule)
    with pytest.raises(TraceInputError, match=message):
        estimate(image, (30.0, 60.0), method="analytic", **rule)


def test_trace_names_a_model_that_is_not_a_loaded_tracer(image):
    with pytest.raises(TraceInputError, match="model must be a loaded tracer .* got str"):
        trace(image, (30.0, 60.0), model="checkpoints/tracer.pt")


def test_bad_input_is_refused_before_any_work(image, monkeypatch):
    """Neither the image's preparation nor the trace runs: the error comes first and alone."""

    def must_not_run(*args, **kwargs):
        raise AssertionError("work started before the arguments were checked")

    monkeypatch.setattr(tracing, "prepare", must_not_run)
    monkeypatch.setattr(state_module, "trace_with_retry", must_not_run)
    with pytest.raises(TraceInputError, match="start_xy"):
        trace(image, (np.nan, 0.0))
    with pytest.raises(TraceInputError, match="start_xy"):
        estimate(image, (500.0, 60.0))
    with pytest.raises(TraceInputError, match="image dtype"):
        estimate(image.astype(np.float64), (30.0, 60.0))


@pytest.mark.parametrize(
    ("endpoints", "message"),
    [
        pytest.param([(1.0, 2.0, 3.0)], r"endpoints must be a list of finite \(x, y\) pixel pairs, got shape \(1, 3\)", id="triples"),
        pytest.param([(1.0, np.nan)], "endpoints must be a list of finite", id="NaN"),
        pytest.param([(1.0, 2.0), (3.0,)], "endpoints must be a list of finite", id="ragged"),
    ],
)
def test_malformed_endpoints_and_methods_are_named(image, endpoints, message):
    with pytest.raises(TraceInputError, match=message):
        trace(image, (30.0, 60.0), method="analytic", endpoints=endpoints)
    with pytest.raises(TraceInputError, match="unknown tracing method 'magic': choose one of learned, analytic"):
        estimate(image, (30.0, 60.0), method="magic")


def test_input_errors_are_value_errors_so_the_next_start_point_is_tried(image):
    """behaviours.perception_actions.EstimateState catches ValueError per start point and tries the next one."""
    starts = [(np.nan, 60.0), (500.0, 60.0), (22.0, 60.0)]
    errors, traced = [], None
    for start in starts:
        try:
            traced = trace(image, start, method="analytic")
            break
        except ValueError as error:
            errors.append(error)
    assert [type(e) for e in errors] == [TraceInputError, TraceInputError]
    assert traced is not None and traced.length_px > 100


def test_a_good_image_without_cable_near_the_start_is_not_an_input_error(image):
    """The start is well-formed and inside the image; the scene just has no cable there (a plain ValueError)."""
    with pytest.raises(ValueError, match="no cable near the start") as error:
        trace(image, (80.0, 110.0), method="analytic")
    assert not isinstance(error.value, TraceInputError)


def test_the_other_tracer_of_each_and_an_unknown_one_named():
    from perception.tracing import other_method

    assert (other_method("learned"), other_method("analytic")) == ("analytic", "learned")
    with pytest.raises(TraceInputError, match="unknown tracing method 'spline'"):
        other_method("spline")
