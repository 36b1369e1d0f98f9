"""Manipulation primitives as validated plans in workspace coordinates, executed through `hardware`."""

from manipulation.demonstration import Demonstration, DemonstrationAction, DemonstrationError, load_demonstration, save_demonstration
from manipulation.execution import ExecutionResult, execute
from manipulation.grasp_poses import GraspPose, grasp_pose
from manipulation.plans import Grasp, Home, Plan, PlanFailure, Release, Step, Waypoint
from manipulation.primitives import (
    escalated_partial_pull_m,
    plan_cage_pinch_dilation,
    plan_endpoint_separation,
    plan_exposure,
    plan_perturbation,
    plan_pick_and_place,
    plan_touching_end_pull,
)
from manipulation.validation import check_clearance, clearance_radius_m, validate

__all__ = [
    "Demonstration",
    "DemonstrationAction",
    "DemonstrationError",
    "ExecutionResult",
    "Grasp",
    "GraspPose",
    "Home",
    "Plan",
    "PlanFailure",
    "Release",
    "Step",
    "Waypoint",
    "check_clearance",
    "clearance_radius_m",
    "escalated_partial_pull_m",
    "execute",
    "grasp_pose",
    "load_demonstration",
    "plan_cage_pinch_dilation",
    "plan_endpoint_separation",
    "plan_exposure",
    "plan_perturbation",
    "plan_pick_and_place",
    "plan_touching_end_pull",
    "save_demonstration",
    "validate",
]
