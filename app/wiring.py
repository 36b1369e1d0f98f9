"""Connects the behaviours' service protocols to the real perception, manipulation and hardware, under one session's config."""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections.abc import Callable

import numpy as np

from app.backends import Backend
from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed
from behaviours.services import Services, SessionClock
from config import AppConfig, RobotConfig
from hardware.interfaces import GraspMode, Observation
from hardware.workspace import Workspace

_GRASP_SEPARATION_MARGIN = 1.2  # cage and pinch points this much farther apart than the grippers must stay


def make_services(config: AppConfig, backend: Backend, record) -> Services:
    rng = np.random.default_rng(config.session.seed)
    requirements = grasp_requirements(config.robot, backend.workspace)  # one reachable-pixel image for both
    costs = config.compute_costs if config.session.compute_clock == "modelled" else None
    clock = SessionClock(backend.robot, costs, on_charge=lambda **charge: record.event("compute", **charge))
    if backend.faults is not None:  # the simulated cell's injected faults, in the record as they happen
        backend.faults.listen(lambda fault: record.event("fault_injected", fault=fault.fault, detail=fault.detail))
    return Services(
        camera=backend.camera,
        robot=backend.robot,
        perception=CablePerception(
            config, backend.workspace, requirements, adapters_px=backend.adapters_px, longest_cable_m=backend.longest_cable_m
        ),
        manipulation=CableManipulation(config, backend, rng, requirements, clock),
        record=record,
        clock=clock,
        rng=rng,
    )


class CablePerception:
    """The perception pipeline as the behaviours call it, with this session's settings and robot."""

    def __init__(
        self,
        config: AppConfig,
        workspace: Workspace,
        requirements,
        adapters_px: Callable[[], tuple] = lambda: (),
        longest_cable_m: float | None = None,
    ):
        self.config, self.workspace, self.requirements = config, workspace, requirements
        self.cable_length_px = config.cable.length_m * workspace.px_per_m
        self.adapters_px = adapters_px  # the adapters' (x, y) now, as the backend knows them (`Backend.adapters_px`)
        # where a back trace of an inspection must have come to its cable's end (`Backend.longest_cable_m`)
        self.longest_cable_px = None if longest_cable_m is None else longest_cable_m * workspace.px_per_m

    def detect_endpoints(self, observation: Observation):
        from perception.endpoints import detect_endpoints

        return [endpoint.xy for endpoint in detect_endpoints(observation.image)]

    def cable_exits(self, observation: Observation):
        from perception.endpoints import detect_cable_exits

        return detect_cable_exits(observation.image)

    def touching_ends(self, observation: Observation):
        from perception.endpoints import detect_touching_ends

        return detect_touching_ends(observation.image)

    def estimate(self, observation: Observation, start_xy, endpoints_xy, *, knot_rule: str, retry_from_other_end: bool):
        from perception.state import OtherEndRetry, estimate

        perception = self.config.perception
        return estimate(
            observation.image,
            start_xy,
            method=perception.tracer,
            depth_m=observation.depth_m,
            workspace=self.workspace,
            endpoints=list(endpoints_xy),
            topology_time_limit_s=perception.topology_time_limit_s,
            knot_rule=knot_rule,
            other_end_retry=OtherEndRetry(self.cable_length_px) if retry_from_other_end else None,
            grasp_requirements=self.requirements,
            cable_length_px=self.cable_length_px,
            step_px=perception.step_px,
            max_steps=perception.max_steps,
        )

    def adapters(self, observation: Observation):
        return self.adapters_px()

    def inspect(self, observation: Observation, starts_xy, adapters_xy, *, other_tracer: bool = False):
        """Each start traced to the adapters, by the session's tracer or (`other_tracer`) the other one."""
        from perception.inspection import inspect_cables
        from perception.tracing import other_method

        perception = self.config.perception
        method = other_method(perception.tracer) if other_tracer else perception.tracer
        return inspect_cables(
            observation.image,
            list(starts_xy),
            list(adapters_xy),
            method=method,
            step_px=perception.step_px,
            max_steps=perception.max_steps,
            cable_length_px=self.longest_cable_px,
        )

    def trace_back(self, observation: Observation, ends_xy, adapters_xy, adapter_indices, starts_xy, *, other_tracer: bool = False):
        """Each adapter of `adapter_indices` traced back along its cable (`perception.inspection.trace_back`), by the
        session's tracer or (`other_tracer`) the other one."""
        from perception.inspection import trace_back
        from perception.tracing import other_method

        perception = self.config.perception
        return trace_back(
            observation.image,
            list(ends_xy),
            list(adapters_xy),
            list(adapter_indices),
            list(starts_xy),
            method=other_method(perception.tracer) if other_tracer else perception.tracer,
            step_px=perception.step_px,
            max_steps=perception.max_steps,
            cable_length_px=self.longest_cable_px,
        )


def grasp_requirements(robot_config: RobotConfig, workspace: Workspace):
    """What this robot's grippers need of grasp points, in the camera's pixels: distance, room, reach."""
    from manipulation import clearance_radius_m
    from perception.state import GraspRequirements

    return GraspRequirements(
        min_separation_px=_GRASP_SEPARATION_MARGIN * robot_config.min_arm_separation_m * workspace.px_per_m,
        pinch_clearance_px=clearance_radius_m(GraspMode.PINCH) * workspace.px_per_m,
        cage_clearance_px=clearance_radius_m(GraspMode.CAGE) * workspace.px_per_m,
        reachable=_reachable_pixels(workspace),
    )


def _reachable_pixels(workspace: Workspace) -> np.ndarray:
    """Pixels over table points that at least one arm reaches."""
    k = workspace.intrinsics
    cols, rows = np.meshgrid(np.arange(k.width_px, dtype=float), np.arange(k.height_px, dtype=float))
    table_m = workspace.pixel_to_table(np.column_stack([cols.ravel(), rows.ravel()]), None)
    return workspace.reached_by_either(table_m).reshape(rows.shape)


class CableManipulation:
    """Plans the move a behaviour asks for from the latest look, refuses a plan that cannot be made, executes the rest."""

    def __init__(self, config: AppConfig, backend: Backend, rng: np.random.Generator, requirements, clock: SessionClock):
        self.config, self.backend, self.rng, self.requirements, self.clock = config, backend, rng, requirements, clock

    @contextlib.contextmanager
    def _planning(self):
        """Charges the planning inside to the session clock (a refused plan too), never the motion after it."""
        started, started_cpu = time.perf_counter(), time.thread_time()
        try:
            yield
        finally:
            self.clock.add_compute("plan", time.perf_counter() - started, cpu_s=time.thread_time() - started_cpu)

    def perturb_anywhere(self, observation: Observation, cancel: threading.Event):
        from manipulation import plan_perturbation
        from perception.endpoints import cable_mask

        with self._planning():
            rows, cols = np.nonzero(cable_mask(observation.image))
            if len(rows) == 0:
                raise JobFailed(FailureKind.PRECONDITION, "no_cable", "no cable in view to perturb: it left the workspace")
            pick = self.rng.integers(len(rows))
            near_px = float(cols[pick]), float(rows[pick])
            plan = plan_perturbation(observation, self.backend.workspace, endpoint_px=near_px, rng=self.rng, robot_config=self.config.robot)
        return self._run(plan, cancel)

    def perturb_at(self, observation: Observation, grasp_px, cancel: threading.Event):
        from manipulation import plan_perturbation

        with self._planning():
            plan = plan_perturbation(observation, self.backend.workspace, grasp_px=grasp_px, rng=self.rng, robot_config=self.config.robot)
        return self._run(plan, cancel)

    def perturb_near_trace(self, observation: Observation, state, near_px, cancel: threading.Event):
        from manipulation import plan_perturbation
        from perception.endpoints import cable_mask
        from perception.state.grasp_points import nearest_graspable

        with self._planning():
            grasp_px = nearest_graspable(
                state.trace.points, state.crossings, cable_mask(observation.image), near_px, requirements=self.requirements
            )
            if grasp_px is None:
                raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "no point on the trace has room for the pinch")
            plan = plan_perturbation(
                observation,
                self.backend.workspace,
                grasp_px=grasp_px,
                trace_px=state.trace.points,
                rng=self.rng,
                robot_config=self.config.robot,
            )
        return self._run(plan, cancel)

    def expose(self, observation: Observation, exit_px, trace_px, cancel: threading.Event):
        from manipulation import plan_exposure

        with self._planning():
            plan = plan_exposure(observation, self.backend.workspace, exit_px=exit_px, robot_config=self.config.robot, trace_px=trace_px)
        return self._run(plan, cancel)

    def pull_end_off_strand(self, observation: Observation, end, cancel: threading.Event):
        from manipulation import plan_touching_end_pull

        with self._planning():
            plan = plan_touching_end_pull(
                observation, self.backend.workspace, end_px=end.xy, stem_direction=end.stem_direction, robot_config=self.config.robot
            )
        return self._run(plan, cancel)

    def dilate(
        self,
        observation: Observation,
        state,
        *,
        partial: bool,
        near_knot: bool,
        partial_pull_m: float,
        wiggle: bool,
        cancel: threading.Event,
    ):
        from manipulation import plan_cage_pinch_dilation

        with self._planning():
            pinch_px, cage_px = self._dilation_grasps(observation, state, partial, near_knot)
            plan = plan_cage_pinch_dilation(
                observation,
                self.backend.workspace,
                pinch_px=pinch_px,
                cage_px=cage_px,
                trace_px=state.trace.points,
                robot_config=self.config.robot,
                partial=partial,
                partial_pull_m=partial_pull_m,
                wiggle=wiggle,
            )
        return self._run(plan, cancel)

    def _dilation_grasps(self, observation: Observation, state, partial: bool, near_knot: bool):
        """The knot's cage-pinch points (near it where asked); a retrace with no knot seen, loosened before where it looped."""
        from perception.endpoints import cable_mask
        from perception.state.grasp_points import near_knot_grasp_points, retrace_grasp_points

        if state.grasp is not None:
            if partial and near_knot:
                near = near_knot_grasp_points(state, cable_mask(observation.image), requirements=self.requirements)
                if near is not None:
                    return near.pinch_px, near.cage_px
            return state.grasp.pinch_px, state.grasp.cage_px
        if not partial:
            raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "a knot was found but no graspable cage-pinch points")
        points = retrace_grasp_points(state.trace.points, state.crossings, cable_mask(observation.image), requirements=self.requirements)
        if points is None:
            raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "no graspable cage-pinch points before the retrace")
        return points

    def separate_endpoints(self, observation: Observation, state, cancel: threading.Event):
        """From the trace's two ends; a far end found by length lies against another strand, so it is grasped along the trace."""
        from manipulation import plan_endpoint_separation

        points = state.trace.points
        if state.trace.end.name != "ENDPOINT" and not state.end_by_length:
            raise JobFailed(
                FailureKind.PRECONDITION, "one_endpoint", f"the trace ended by {state.trace.end.name}, not at the other endpoint"
            )
        with self._planning():
            plan = plan_endpoint_separation(
                observation,
                self.backend.workspace,
                endpoints_px=[points[0], points[-1]],
                robot_config=self.config.robot,
                cable_length_m=self.config.cable.length_m,
                trace_px=points if state.end_by_length else None,
            )
        return self._run(plan, cancel)

    def map_action(self, state, action, *, by: str):
        """A demonstration action on `state`'s trace, in this camera's scale; a trace that cannot hold its pick is a precondition failure."""
        from manipulation.demonstration_mapping import map_action

        try:
            return map_action(state.trace.points, state.crossing_positions, action, px_per_m=self.backend.workspace.px_per_m, by=by)
        except ValueError as error:
            raise JobFailed(FailureKind.PRECONDITION, "action_not_on_trace", str(error)) from None

    def pick_and_place(self, observation: Observation, state, mapped, cancel: threading.Event):
        """The demonstrated arm carries the pick at the demonstrated height (the robot's lift height, for this move), under the held strand if there is one."""
        return self._run(self._pick_and_place_plan(observation, state, mapped), cancel)

    def hold_slide_m(self, observation: Observation, state, mapped) -> float | None:
        """How far along the trace the plan of `mapped` moves its held strand for the arms' room; None where no plan is found."""
        from manipulation import PlanFailure

        plan = self._pick_and_place_plan(observation, state, mapped)
        return None if isinstance(plan, PlanFailure) else plan.parameters["hold_slide_m"]

    def carry_moved_aside(self, mapped, away_m: float):
        """`mapped` with its place moved `away_m` square to the carry, away from the held strand."""
        from manipulation.demonstration_mapping import carry_moved_aside

        return carry_moved_aside(mapped, away_m * self.backend.workspace.px_per_m)

    def carry_around_the_hold(self, mapped, clearance_m: float):
        """`mapped` with its carry bent over a point `clearance_m` from the held strand's grasp."""
        from manipulation.demonstration_mapping import carry_around_the_hold

        return carry_around_the_hold(mapped, clearance_m * self.backend.workspace.px_per_m)

    def put_back_where_it_began(self, state, first_state, *, end: str, arc_m: float, lift_m: float):
        """A point of the cable carried back to where it lay on `first_state`'s trace, in this camera's scale; a trace too short for it is a precondition failure."""
        from manipulation.demonstration_mapping import put_back_where_it_began

        try:
            return put_back_where_it_began(
                state.trace.points, first_state.trace.points, px_per_m=self.backend.workspace.px_per_m, end=end, arc_m=arc_m, lift_m=lift_m
            )
        except ValueError as error:
            raise JobFailed(FailureKind.PRECONDITION, "action_not_on_trace", str(error)) from None

    def _pick_and_place_plan(self, observation: Observation, state, mapped):
        from manipulation import plan_pick_and_place

        with self._planning():
            return plan_pick_and_place(
                observation,
                self.backend.workspace,
                pick_px=mapped.pick_px,
                place_px=mapped.place_px,
                robot_config=dataclasses.replace(self.config.robot, lift_height_m=mapped.lift_m),
                arm=mapped.arm,
                trace_px=state.trace.points,
                hold_px=mapped.hold_px,
                hold_lift_m=mapped.hold_lift_m,
                carry_via_px=mapped.carry_via_px,
            )

    def _run(self, plan, cancel: threading.Event):
        from manipulation import PlanFailure, execute

        if isinstance(plan, PlanFailure):
            raise JobFailed(FailureKind.PLANNING, plan.reason, plan.message)
        return execute(plan, self.backend.robot, cancel)
