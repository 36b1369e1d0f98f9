"""What the behaviours act through, injected at `tree.setup(services=...)`.

Behaviours know only these protocols; `app` wires them to the real perception, manipulation and
hardware, and tests wire them to fakes.
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import numpy as np

from hardware.interfaces import BimanualRobot, Camera, Observation


class ActionOutcome(Protocol):
    ok: bool
    reason: str | None
    message: str
    robot_seconds: float
    parameters: dict  # what the move's plan chose (grasp points, pull length), for the record


class PerceptionService(Protocol):
    def detect_endpoints(self, observation: Observation) -> Sequence[tuple[float, float]]:
        """Endpoint pixels (x, y) usable as trace starts, best first."""

    def estimate(self, observation: Observation, start_xy, endpoints_xy) -> Any:
        """A `perception.state.CableState` (trace, crossings, topology, grasp points)."""


class ManipulationService(Protocol):
    """Each call plans, validates and executes one primitive; it raises `JobFailed` when no plan exists."""

    def perturb(self, observation: Observation, near_px, cancel: threading.Event) -> ActionOutcome: ...

    def perturb_tangle(self, observation: Observation, state: Any, near_px, cancel: threading.Event) -> ActionOutcome:
        """Perturb at the graspable point of `state`'s trace nearest to `near_px` (where a refused move was aimed)."""

    def perturb_skipped(self, observation: Observation, state: Any, cancel: threading.Event) -> ActionOutcome:
        """Perturb at the visible cable `state`'s trace left out (`state.coverage.skipped_xy`)."""

    def expose(self, observation: Observation, state: Any, cancel: threading.Event) -> ActionOutcome: ...

    def dilate(self, observation: Observation, state: Any, partial: bool, repeats: int, cancel: threading.Event) -> ActionOutcome:
        """Dilate `state`'s first knot; `repeats`: times this dilation just ran in a row from a look like this
        one (a partial one under `session.escalate_partial_dilation_runs`: from any look)."""

    def separate_endpoints(self, observation: Observation, state: Any, cancel: threading.Event) -> ActionOutcome: ...


class SessionClock:
    """Session time as a robot would spend it: robot motion plus the time spent computing."""

    def __init__(self, robot: BimanualRobot):
        self._robot = robot
        self._compute_s = 0.0
        self._lock = threading.Lock()

    def add_compute(self, seconds: float) -> None:
        with self._lock:
            self._compute_s += seconds

    @property
    def seconds(self) -> float:
        with self._lock:
            return self._robot.robot_seconds + self._compute_s


@dataclass
class Services:
    camera: Camera
    robot: BimanualRobot
    perception: PerceptionService
    manipulation: ManipulationService
    record: Any  # app.record.SessionRecord or a stand-in with .event() and .save_image()
    clock: SessionClock
    rng: np.random.Generator
    worker: ThreadPoolExecutor = field(default_factory=lambda: ThreadPoolExecutor(max_workers=1, thread_name_prefix="job"))

    def close(self) -> None:
        self.worker.shutdown(wait=True, cancel_futures=True)
