"""Connecting the behaviours' service protocols to the real perception, manipulation and hardware."""
from __future__ import annotations

import threading

import numpy as np

from app.backends import Backend
from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed
from behaviours.services import Services, SessionClock
from config import AppConfig
from hardware.interfaces import Observation
from hardware.workspace import Workspace

_GRASP_SEPARATION_MARGIN = 1.2  # cage and pinch points this much farther apart than the grippers must stay
_PARTIAL_SPAN_MARGIN = 1.5  # a partial dilation's points lie this much farther apart along the trace


def make_services(config: AppConfig, backend: Backend, record) -> Services:
    import torch

    # batch-1 steps of these small networks are fastest on one thread; more threads spin-wait
    # against the ticking thread and the simulator and made a trace tens of times slower
    torch.set_num_threads(1)
    rng = np.random.default_rng(config.session.seed)
    return Services(
        camera=backend.camera,
        robot=backend.robot,
        perception=CablePerception(config, backend.workspace),
        manipulation=CableManipulation(config, backend, rng),
        record=record,
        clock=SessionClock(backend.robot),
        rng=rng,
    )


class CablePerception:
    def __init__(self, config: AppConfig, workspace: Workspace):
        self.config, self.workspace = config, workspace

    def detect_endpoints(self, observation: Observation):
        from perception.endpoints import detect_endpoints

        return [endpoint.xy for endpoint in detect_endpoints(observation.image)]

    def estimate(self, observation: Observation, start_xy, endpoints_xy):
        from perception.state import estimate

        return estimate(
            observation.image,
            start_xy,
            method=self.config.perception.tracer,
            depth_m=observation.depth_m,
            workspace=self.workspace,
            endpoints=list(endpoints_xy),
            topology_time_limit_s=self.config.perception.topology_time_limit_s,
            knot_rule=self.config.perception.knot_rule,
            min_grasp_separation_px=_GRASP_SEPARATION_MARGIN * self.config.robot.min_arm_separation_m * self.workspace.px_per_m,
        )


class CableManipulation:
    """Plans each primitive from the latest state, refuses a plan that cannot be made, executes the rest."""

    def __init__(self, config: AppConfig, backend: Backend, rng: np.random.Generator):
        self.config, self.backend, self.rng = config, backend, rng

    def perturb(self, observation: Observation, near_px, cancel: threading.Event):
        from manipulation import plan_perturbation

        if near_px is None:
            near_px = self._any_cable_pixel(observation)
        return self._run(plan_perturbation(observation, self.backend.workspace, endpoint_px=near_px, rng=self.rng, robot_config=self.config.robot), cancel)

    def expose(self, observation: Observation, state, cancel: threading.Event):
        from manipulation import plan_exposure

        points = state.trace.points
        plan = plan_exposure(observation, self.backend.workspace, exit_px=points[-1], robot_config=self.config.robot, trace_px=points)
        return self._run(plan, cancel)

    def dilate(self, observation: Observation, state, partial: bool, cancel: threading.Event):
        from manipulation import plan_cage_pinch_dilation

        if state.grasp is not None:
            pinch_px, cage_px = state.grasp.pinch_px, state.grasp.cage_px
        elif partial:
            span_px = _PARTIAL_SPAN_MARGIN * self.config.robot.min_arm_separation_m * self.backend.workspace.px_per_m
            pinch_px, cage_px = _around_trace_end(state.trace.points, span_px)
        else:
            raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "a knot was found but no graspable cage-pinch points")
        plan = plan_cage_pinch_dilation(
            observation,
            self.backend.workspace,
            pinch_px=pinch_px,
            cage_px=cage_px,
            trace_px=state.trace.points,
            robot_config=self.config.robot,
            partial=partial,
        )
        return self._run(plan, cancel)

    def separate_endpoints(self, observation: Observation, state, cancel: threading.Event):
        from manipulation import plan_endpoint_separation

        points = state.trace.points
        if state.trace.end.name != "ENDPOINT":
            raise JobFailed(FailureKind.PRECONDITION, "one_endpoint", f"the trace ended by {state.trace.end.name}, not at the other endpoint")
        plan = plan_endpoint_separation(
            observation,
            self.backend.workspace,
            endpoints_px=[points[0], points[-1]],
            robot_config=self.config.robot,
            cable_length_m=self.config.cable.length_m,
        )
        return self._run(plan, cancel)

    def _run(self, plan, cancel: threading.Event):
        from manipulation import PlanFailure, execute

        if isinstance(plan, PlanFailure):
            raise JobFailed(FailureKind.PLANNING, plan.reason, plan.message)
        return execute(plan, self.backend.robot, cancel)

    def _any_cable_pixel(self, observation: Observation):
        from perception.endpoints import cable_mask

        rows, cols = np.nonzero(cable_mask(observation.image))
        if len(rows) == 0:
            raise JobFailed(FailureKind.PRECONDITION, "no_cable", "no cable visible to perturb")
        pick = self.rng.integers(len(rows))
        return float(cols[pick]), float(rows[pick])


def _around_trace_end(points: np.ndarray, span_px: float):
    """Two trace points `span_px` apart along the trace around where it looped back: the stretch a partial dilation loosens."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    from_end = np.concatenate([[0.0], np.cumsum(steps[::-1])])[::-1]
    cage = int(np.argmin(np.abs(from_end - span_px * 0.5)))
    pinch = int(np.argmin(np.abs(from_end - span_px * 1.5)))
    return points[pinch], points[cage]
