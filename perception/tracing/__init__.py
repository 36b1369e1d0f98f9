"""Cable tracing: an ordered pixel trace of one cable from a start pixel near one of its endpoints.

`trace(image, start_xy, method=...)` validates its arguments (a bad one is a `TraceInputError`, before
any work), snaps the start onto the cable and runs the learned tracer (initialised by the analytic
one, as in HANDLOOM) or the analytic tracer alone. Both stop by the same rules (`stopping.py`):
EDGE, ENDPOINT, RETRACE or FINISHED. Each step's confidence comes with the result. Its speed (one
torch thread, the model loaded once and compiled) is perception.learning.inference's, so it holds
however `trace` is called.
"""

from __future__ import annotations

import time

import numpy as np

from perception.tracing.analytic import trace_analytic
from perception.tracing.image_input import TraceInputError, check_image, check_start, prepare, snap_start
from perception.tracing.result import UNSURE_BELOW, TraceEnd, TraceResult
from perception.tracing.stopping import MAX_STEPS, STEP_PX, StopRules

ENDPOINT, EDGE, RETRACE, FINISHED = TraceEnd.ENDPOINT, TraceEnd.EDGE, TraceEnd.RETRACE, TraceEnd.FINISHED
METHODS = ("learned", "analytic")


def other_method(method: str) -> str:
    """The tracer that is not `method`: a second opinion, since the two go wrong in different places."""
    if method not in METHODS:
        raise TraceInputError(f"unknown tracing method {method!r}: choose one of {', '.join(METHODS)}")
    return next(m for m in METHODS if m != method)


def trace(
    image: np.ndarray,
    start_xy,
    *,
    method: str = "learned",
    endpoints=None,
    step_px: float = STEP_PX,
    max_steps: int = MAX_STEPS,
    model=None,
    rules: StopRules | None = None,
) -> TraceResult:
    """Trace the cable that starts near `start_xy` ((x, y) pixels) in an H x W uint8 greyscale image.

    `endpoints`: known cable ends / adapters ((x, y) list); reaching one ends the trace (ENDPOINT),
    otherwise the trace ends where no cable lies ahead. `model`: a loaded tracer model for
    method="learned" (default: the committed checkpoint). `step_px` and `max_steps` (a session passes
    its `perception` config's) set the stop rules; `rules` replaces them whole.
    """
    started = time.perf_counter()
    known = check_trace_inputs(image, start_xy, method=method, endpoints=endpoints)
    if model is not None and not (hasattr(model, "predict") and hasattr(model, "crop_px")):
        raise TraceInputError(f"model must be a loaded tracer (perception.learning.inference.load_tracer), got {type(model).__name__}")
    rules = rules or StopRules(step_px=step_px, max_steps=max_steps)
    cable = prepare(image)
    start = snap_start(cable, start_xy)
    if method == "analytic":
        points, end, steps = trace_analytic(cable, start, rules, known)
        confidence = np.ones(steps)
    else:
        from perception.tracing.learned import trace_learned

        points, end, steps, confidence = trace_learned(cable, start, rules, known, model)
    return TraceResult(points, end, method, steps, time.perf_counter() - started, confidence)


def check_trace_inputs(image, start_xy, *, method: str = "learned", endpoints=None) -> np.ndarray | None:
    """Refuse bad arguments with one TraceInputError naming them, before any work; the endpoints as an array."""
    if method not in METHODS:
        raise TraceInputError(f"unknown tracing method {method!r}: choose one of {', '.join(METHODS)}")
    check_image(image)
    check_start(start_xy, image.shape)
    return _as_endpoints(endpoints)


def _as_endpoints(endpoints) -> np.ndarray | None:
    if endpoints is None:
        return None
    try:
        known = np.asarray(endpoints, dtype=float)
    except (TypeError, ValueError):
        raise TraceInputError(f"endpoints must be a list of finite (x, y) pixel pairs, got {endpoints!r}") from None
    if known.size == 0:
        return None
    if known.ndim != 2 or known.shape[1] != 2 or not np.all(np.isfinite(known)):
        raise TraceInputError(f"endpoints must be a list of finite (x, y) pixel pairs, got shape {known.shape}")
    return known


__all__ = [
    "EDGE",
    "ENDPOINT",
    "FINISHED",
    "METHODS",
    "RETRACE",
    "UNSURE_BELOW",
    "StopRules",
    "TraceEnd",
    "TraceInputError",
    "TraceResult",
    "check_trace_inputs",
    "other_method",
    "trace",
]
