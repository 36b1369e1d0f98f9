"""What the behaviours act through, injected at `tree.setup(services=...)`.

Behaviours know only these protocols; `app` wires them to the real perception, manipulation and
hardware, and tests wire them to fakes.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from config import ComputeCostsConfig
from hardware.interfaces import BimanualRobot, Camera, Observation


class RecordWriteError(OSError):
    """The session record could not be written (a full disk, a lost mount): the session must stop.

    A robot that goes on moving without its record leaves nobody able to say what it did, so no
    behaviour turns this into a failed branch; it ends the session.
    """


class ActionOutcome(Protocol):
    ok: bool
    reason: str | None
    message: str
    robot_seconds: float
    parameters: dict  # what the move's plan chose (grasp points, pull length), for the record


class PerceptionService(Protocol):
    def detect_endpoints(self, observation: Observation) -> Sequence[tuple[float, float]]:
        """Endpoint pixels (x, y) usable as trace starts, best first."""

    def cable_exits(self, observation: Observation) -> Sequence[tuple[float, float]]:
        """(x, y) on each strand that leaves the view (an end lies beyond it)."""

    def touching_ends(self, observation: Observation) -> Sequence[Any]:
        """`perception.endpoints.TouchingEnd`s: ends that run into another strand."""

    def estimate(self, observation: Observation, start_xy, endpoints_xy, *, knot_rule: str, retry_from_other_end: bool) -> Any:
        """A `perception.state.CableState` (trace, crossings, topology, grasp points for the first knot by `knot_rule`)."""

    def adapters(self, observation: Observation) -> Sequence[tuple[float, float]]:
        """(x, y) of each cable's adapter, the ports an inspection traces to; empty where the workcell knows none."""

    def inspect(self, observation: Observation, starts_xy, adapters_xy, *, other_tracer: bool = False) -> Sequence[Any]:
        """A `perception.inspection.InspectionResult` per start of `starts_xy`, traced by the session's tracer or, with
        `other_tracer`, by the other one (a second opinion)."""

    def trace_back(
        self, observation: Observation, ends_xy, adapters_xy, adapter_indices, starts_xy, *, other_tracer: bool = False
    ) -> Sequence[Any]:
        """A `perception.inspection.BackTrace` per adapter of `adapter_indices` with an end among `ends_xy` at it (or a tip
        the mask shows): its cable traced back from there, stopping at the `starts_xy` already traced or where the cable
        ends; by the session's tracer or, with `other_tracer`, by the other one."""


class ManipulationService(Protocol):
    """Each call plans, validates and executes the one move it is asked for; it raises `JobFailed` when no plan exists.

    It chooses nothing: where a move is for and how far it pulls come from the behaviour.
    """

    def perturb_anywhere(self, observation: Observation, cancel: threading.Event) -> ActionOutcome:
        """Perturb at a random cable pixel."""

    def perturb_at(self, observation: Observation, grasp_px, cancel: threading.Event) -> ActionOutcome:
        """Perturb, grasping at `grasp_px`."""

    def perturb_near_trace(self, observation: Observation, state: Any, near_px, cancel: threading.Event) -> ActionOutcome:
        """Perturb at the graspable point of `state`'s trace nearest to `near_px`."""

    def expose(self, observation: Observation, exit_px, trace_px, cancel: threading.Event) -> ActionOutcome:
        """Drag the cable that leaves the view at `exit_px` back in (along `trace_px` where the trace is known)."""

    def pull_end_off_strand(self, observation: Observation, end: Any, cancel: threading.Event) -> ActionOutcome:
        """Pull a `TouchingEnd` back along its own cable, off the strand it runs into."""

    def dilate(
        self,
        observation: Observation,
        state: Any,
        *,
        partial: bool,
        near_knot: bool,
        partial_pull_m: float,
        wiggle: bool,
        cancel: threading.Event,
    ) -> ActionOutcome:
        """Cage-pinch dilation of `state`'s first knot (`partial`: by `partial_pull_m`; `near_knot`: grasps searched near the knot)."""

    def separate_endpoints(self, observation: Observation, state: Any, cancel: threading.Event) -> ActionOutcome: ...

    def map_action(self, state: Any, action: Any, *, by: str) -> Any:
        """Where a `manipulation.demonstration.DemonstrationAction` picks and places on `state`'s trace (a `MappedAction`)."""

    def pick_and_place(self, observation: Observation, state: Any, mapped: Any, cancel: threading.Event) -> ActionOutcome:
        """Pick at a `MappedAction`'s pick (along `state`'s trace), carry it at its lift height, put it down at its place."""

    def hold_slide_m(self, observation: Observation, state: Any, mapped: Any) -> float | None:
        """How far along `state`'s trace the plan of a `MappedAction` moves its held strand for the arms' room (None: no plan)."""

    def carry_moved_aside(self, mapped: Any, away_m: float) -> Any:
        """A `MappedAction` with its place moved `away_m` square to the carry, away from its held strand."""

    def carry_around_the_hold(self, mapped: Any, clearance_m: float) -> Any:
        """A `MappedAction` whose carry bends over a point `clearance_m` from its held strand's grasp, on the side the straight carry passes."""

    def put_back_where_it_began(self, state: Any, first_state: Any, *, end: str, arc_m: float, lift_m: float) -> Any:
        """A `MappedAction` carrying the point `arc_m` from `end` ("free" or "adapter") of `state`'s trace back to where it lay on `first_state`'s."""


class SessionClock:
    """Session time as a robot would spend it: robot motion plus the time spent computing.

    With `costs` (the modelled clock) each perception and planning call is charged a fixed cost
    from the table, so a seeded session takes the same course however busy the machine is; without
    (the measured clock) it is charged the wall time it took. Measured compute is kept either way,
    and `on_charge(**fields)` hears of every call (the session record's "compute" events).
    """

    def __init__(self, robot: BimanualRobot, costs: ComputeCostsConfig | None = None, on_charge=None):
        self._robot, self._costs, self._on_charge = robot, costs, on_charge
        self._charged_s = 0.0
        self._measured_s = 0.0
        self._lock = threading.Lock()

    def add_compute(self, call: str, measured_s: float, *, cpu_s: float | None = None, trace_steps: int = 0) -> float:
        """Charge one call (`call` names its row in the cost table, `cpu_s` its thread's CPU time); returns the seconds charged."""
        charged = measured_s if self._costs is None else modelled_cost(self._costs, call, trace_steps)
        with self._lock:
            self._charged_s += charged
            self._measured_s += measured_s
        if self._on_charge is not None:
            self._on_charge(call=call, measured_s=measured_s, cpu_s=cpu_s, charged_s=charged, trace_steps=trace_steps)
        return charged

    @property
    def measured_compute_seconds(self) -> float:
        with self._lock:
            return self._measured_s

    @property
    def compute_seconds(self) -> float:
        with self._lock:
            return self._charged_s

    @property
    def seconds(self) -> float:
        with self._lock:
            return self._robot.robot_seconds + self._charged_s


COMPUTE_CALLS = ("detect_endpoints", "find_hidden_ends", "estimate", "plan")


def modelled_cost(costs: ComputeCostsConfig, call: str, trace_steps: int = 0) -> float:
    """A call's cost on the modelled clock: its fixed cost, and per traced step for an estimate."""
    if call not in COMPUTE_CALLS:
        raise ValueError(f"no modelled cost for compute call {call!r}; calls: {', '.join(COMPUTE_CALLS)}")
    fixed = getattr(costs, f"{call}_s")
    return fixed + costs.estimate_per_trace_step_s * trace_steps if call == "estimate" else fixed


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
