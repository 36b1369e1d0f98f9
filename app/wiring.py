"""Connecting the behaviours' service protocols to the real perception, manipulation and hardware."""
from __future__ import annotations

import itertools
import threading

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
    import torch

    # batch-1 steps of these small networks are fastest on one thread; more threads spin-wait
    # against the ticking thread and the simulator and made a trace tens of times slower
    torch.set_num_threads(1)
    rng = np.random.default_rng(config.session.seed)
    requirements = grasp_requirements(config.robot, backend.workspace)  # one reachable-pixel image for both
    return Services(
        camera=backend.camera,
        robot=backend.robot,
        perception=CablePerception(config, backend.workspace, requirements),
        manipulation=CableManipulation(config, backend, rng, requirements),
        record=record,
        clock=SessionClock(backend.robot),
        rng=rng,
    )


class CablePerception:
    def __init__(self, config: AppConfig, workspace: Workspace, requirements):
        from perception.state import OtherEndRetry

        self.config, self.workspace, self.requirements = config, workspace, requirements
        self.cable_length_px = config.cable.length_m * workspace.px_per_m
        self.other_end_retry = OtherEndRetry(self.cable_length_px) if config.perception.retry_from_other_end else None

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
            other_end_retry=self.other_end_retry,
            grasp_requirements=self.requirements,
            cable_length_px=self.cable_length_px,
            retrace_spanning_cable_is_end=self.config.perception.retrace_spanning_cable_is_end,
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
    """Plans each primitive from the latest state, refuses a plan that cannot be made, executes the rest."""

    def __init__(self, config: AppConfig, backend: Backend, rng: np.random.Generator, requirements):
        self.config, self.backend, self.rng, self.requirements = config, backend, rng, requirements

    def perturb(self, observation: Observation, near_px, cancel: threading.Event):
        """Near `near_px`; with none, seek a hidden end first (`session.seek_hidden_endpoints`), else anywhere on the cable."""
        from manipulation import plan_perturbation

        if near_px is None and self.config.session.seek_hidden_endpoints:
            seeking = self._endpoint_seeking_move(observation)
            if seeking is not None:
                return self._run(seeking, cancel)
        if near_px is None:
            near_px = self._any_cable_pixel(observation)
        return self._run(plan_perturbation(observation, self.backend.workspace, endpoint_px=near_px, rng=self.rng, robot_config=self.config.robot), cancel)

    def perturb_tangle(self, observation: Observation, state, near_px, cancel: threading.Event):
        from manipulation import plan_perturbation
        from perception.endpoints import cable_mask
        from perception.state.grasp_points import nearest_graspable

        grasp_px = nearest_graspable(state.trace.points, state.crossings, cable_mask(observation.image), near_px, requirements=self.requirements)
        if grasp_px is None:
            raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "no point on the trace has room for the pinch")
        plan = plan_perturbation(
            observation, self.backend.workspace, grasp_px=grasp_px, trace_px=state.trace.points, rng=self.rng, robot_config=self.config.robot
        )
        return self._run(plan, cancel)

    def perturb_skipped(self, observation: Observation, state, cancel: threading.Event):
        """At the untraced cable; a trace short of the cable with none in view, next to where its strands crowd."""
        from manipulation import plan_perturbation

        if state.coverage.skipped_xy is None:
            raise JobFailed(FailureKind.PRECONDITION, "nothing_skipped", "the trace left no visible cable out")
        if not state.coverage.untraced_px:  # the crowded point lies on the trace, among strands: grasp beside it
            return self.perturb_tangle(observation, state, state.coverage.skipped_xy, cancel)
        plan = plan_perturbation(observation, self.backend.workspace, grasp_px=state.coverage.skipped_xy, rng=self.rng, robot_config=self.config.robot)
        return self._run(plan, cancel)

    def expose(self, observation: Observation, state, cancel: threading.Event):
        from manipulation import plan_exposure

        points = state.trace.points
        plan = plan_exposure(observation, self.backend.workspace, exit_px=points[-1], robot_config=self.config.robot, trace_px=points)
        return self._run(plan, cancel)

    def dilate(self, observation: Observation, state, partial: bool, repeats: int, cancel: threading.Event):
        """With `session.escalate_repeated_dilations`, a repeat wiggles, and a partial one pulls farther;
        with `session.partial_dilation_near_knot`, a partial one grasps next to the knot."""
        from manipulation import escalated_partial_pull_m, plan_cage_pinch_dilation
        from perception.endpoints import cable_mask
        from perception.state.grasp_points import near_knot_grasp_points, retrace_grasp_points

        if state.grasp is not None:
            pinch_px, cage_px = state.grasp.pinch_px, state.grasp.cage_px
            if partial and self.config.session.partial_dilation_near_knot:
                near = near_knot_grasp_points(state, cable_mask(observation.image), requirements=self.requirements)
                if near is not None:
                    pinch_px, cage_px = near.pinch_px, near.cage_px
        elif not partial:
            raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "a knot was found but no graspable cage-pinch points")
        else:
            points = retrace_grasp_points(
                state.trace.points, state.crossings, cable_mask(observation.image), requirements=self.requirements
            )
            if points is None:
                raise JobFailed(FailureKind.PRECONDITION, "no_grasp_points", "no graspable cage-pinch points before the retrace")
            pinch_px, cage_px = points
        escalate = self.config.session.escalate_repeated_dilations and repeats > 0
        plan = plan_cage_pinch_dilation(
            observation,
            self.backend.workspace,
            pinch_px=pinch_px,
            cage_px=cage_px,
            trace_px=state.trace.points,
            robot_config=self.config.robot,
            partial=partial,
            partial_pull_m=escalated_partial_pull_m(repeats if escalate else 0),
            wiggle=escalate,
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
            trace_px=points if state.end_by_length else None,  # the far end lies against another strand
        )
        return self._run(plan, cancel)

    def _run(self, plan, cancel: threading.Event):
        from manipulation import PlanFailure, execute

        if isinstance(plan, PlanFailure):
            raise JobFailed(FailureKind.PLANNING, plan.reason, plan.message)
        return execute(plan, self.backend.robot, cancel)

    def _endpoint_seeking_move(self, observation: Observation):
        """A plan that brings a hidden end into view, or None where the look offers none the arms can make.

        Cable leaving the view is dragged back in (an exposure move): an end lies out there. Else an
        end that runs into another strand (picked at random) is pulled back along its cable, off it.
        """
        from manipulation import PlanFailure, plan_exposure, plan_touching_end_pull
        from perception.endpoints import detect_cable_exits, detect_touching_ends

        workspace, robot = self.backend.workspace, self.config.robot
        ends = detect_touching_ends(observation.image)
        plans = itertools.chain(
            (plan_exposure(observation, workspace, exit_px=xy, robot_config=robot) for xy in detect_cable_exits(observation.image)),
            (
                plan_touching_end_pull(observation, workspace, end_px=ends[i].xy, stem_direction=ends[i].stem_direction, robot_config=robot)
                for i in self.rng.permutation(len(ends))
            ),
        )
        return next((plan for plan in plans if not isinstance(plan, PlanFailure)), None)

    def _any_cable_pixel(self, observation: Observation):
        from perception.endpoints import cable_mask

        rows, cols = np.nonzero(cable_mask(observation.image))
        if len(rows) == 0:
            raise JobFailed(FailureKind.PRECONDITION, "no_cable", "no cable in view to perturb: it left the workspace")
        pick = self.rng.integers(len(rows))
        return float(cols[pick]), float(rows[pick])

