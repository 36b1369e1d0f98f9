"""Stand-ins for the services, scripted per test, so the tree's logic is checked without hardware."""

import enum
import threading
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from behaviours.failures import FailureKind
from behaviours.jobs import JobFailed


class End(enum.Enum):
    ENDPOINT = 1
    EDGE = 2
    RETRACE = 3
    FINISHED = 4


def state(end="ENDPOINT", knots=0, knotted=None, untraced_px=0.0, end_by_length=False, length_fraction=None):
    """A cable state; `untraced_px` above 60 is a trace that skipped visible cable, a `length_fraction` under 0.95 a short one."""
    knotted = bool(knots) if knotted is None else knotted
    return SimpleNamespace(
        trace=SimpleNamespace(points=np.zeros((10, 2)), end=End[end], steps=10),
        crossings=(),
        crossing_count=0,
        topology=SimpleNamespace(
            knots=tuple(range(knots)),
            heuristic_knots=tuple(range(knots)),
            knotted=knotted,
            status="knotted" if knotted else "unknot",
            genus=1 if knotted else 0,
            name=None,  # the knot tables' name; scripted looks that need one set it
        ),
        grasp=None,
        coverage=SimpleNamespace(
            untraced_px=untraced_px,
            whole=untraced_px <= 60.0 and (length_fraction is None or length_fraction >= 0.95),
            skipped_xy=(5.0, 5.0) if untraced_px or (length_fraction or 1.0) < 0.95 else None,
            length_fraction=length_fraction,
        ),
        end_by_length=end_by_length,
    )


@dataclass
class Outcome:
    ok: bool = True
    reason: str | None = None
    message: str = ""
    robot_seconds: float = 5.0
    parameters: dict = field(default_factory=dict)


class FakeRobot:
    def __init__(self):
        self.robot_seconds = 0.0
        self.recoveries = []  # "reset" and "home", in the order the tree asked for them

    def reset(self):
        self.recoveries.append("reset")

    def home(self):
        self.recoveries.append("home")


class FakeCamera:
    """A usable frame per capture (a bright stripe, finite depth), each stamped later than the last, as a real camera's."""

    def __init__(self):
        self.captures = 0

    def capture(self):
        self.captures += 1
        image = np.zeros((8, 8), np.uint8)
        image[3:5] = 200
        return SimpleNamespace(image=image, depth_m=np.ones((8, 8), np.float32), timestamp_s=float(self.captures))


@dataclass
class ScriptedPerception:
    endpoints: list = field(default_factory=list)  # one entry per call: a list of (x, y)
    states: list = field(default_factory=list)  # one entry per call: a state or an exception

    def detect_endpoints(self, observation):
        return self.endpoints.pop(0) if len(self.endpoints) > 1 else self.endpoints[0]

    exits: list = field(default_factory=list)  # cable exits every look reports
    touching: list = field(default_factory=list)  # ends against other strands every look reports
    rules: list = field(default_factory=list)  # (knot_rule, retry_from_other_end) of each estimate

    def estimate(self, observation, start_xy, endpoints, *, knot_rule, retry_from_other_end):
        self.rules.append((knot_rule, retry_from_other_end))
        item = self.states.pop(0) if len(self.states) > 1 else self.states[0]
        if isinstance(item, Exception):
            raise item
        return item

    def cable_exits(self, observation):
        return list(self.exits)

    def touching_ends(self, observation):
        return list(self.touching)

    adapter_positions: list = field(default_factory=list)  # (x, y) of each adapter, every look
    inspections: list = field(default_factory=list)  # what each inspect() call returns: InspectionResults
    inspected: list = field(default_factory=list)  # (starts, adapters) each inspect() call was given

    def adapters(self, observation):
        return list(self.adapter_positions)

    second_opinions: list = field(default_factory=list)  # what each other-tracer inspect() returns; none: it agrees with the first

    def inspect(self, observation, starts_xy, adapters_xy, *, other_tracer=False):
        if other_tracer:
            self.inspected.append((list(starts_xy), list(adapters_xy), "other tracer"))
            if self.second_opinions:
                return self.second_opinions.pop(0)
            first = {tuple(r.start_px): r for r in self.inspections[0]}
            return tuple(first[tuple(start)] for start in starts_xy)
        self.inspected.append((list(starts_xy), list(adapters_xy)))
        return self.inspections.pop(0) if len(self.inspections) > 1 else self.inspections[0]

    back_traces: list = field(default_factory=list)  # what each trace_back() returns: BackTraces; none: no adapter has an end

    def trace_back(self, observation, ends_xy, adapters_xy, adapter_indices, starts_xy, *, other_tracer=False):
        self.inspected.append((list(adapter_indices), list(starts_xy), "back by the other tracer" if other_tracer else "back"))
        return self.back_traces.pop(0) if self.back_traces else ()


class RecordingManipulation:
    """Records each call; `refuse` names the moves for which no plan is found (they raise, as the planner's refusal does)."""

    def __init__(self, robot, outcome=None, block=None, refuse=()):
        self.robot, self.calls, self.outcome, self.block = robot, [], outcome or Outcome(), block
        self.refuse = set(refuse)
        self.cancelled = threading.Event()
        self.dilations = []  # what each dilate() call was asked for
        self.aims = []  # where each perturb_near_trace() call was aimed
        self.mapped = []  # (demonstration action, replay_by) of each map_action() call
        self.placed = []  # the mapped action each pick_and_place() call ran
        self.hold_slides = []  # what each hold_slide_m() call answers, in turn (0.0 once they run out: the hold as mapped)
        self.put_back = []  # (end, state of now, first state) of each put_back_where_it_began() call

    def _act(self, name, cancel):
        self.calls.append(name)
        if name in self.refuse:
            raise JobFailed(FailureKind.PLANNING, "no_clearance", f"no room for the grippers ({name})")
        if self.block is not None:
            while not cancel.is_set():
                time.sleep(0.005)
            self.cancelled.set()
            return Outcome(ok=False, reason="cancelled", message="pre-empted")
        self.robot.robot_seconds += self.outcome.robot_seconds
        return self.outcome

    def perturb_anywhere(self, observation, cancel):
        return self._act("perturb", cancel)

    def perturb_at(self, observation, grasp_px, cancel):
        return self._act("perturb_untraced", cancel)

    def perturb_near_trace(self, observation, state, near_px, cancel):
        self.aims.append(near_px)
        return self._act("perturb_tangle", cancel)

    def expose(self, observation, exit_px, trace_px, cancel):
        return self._act("expose" if trace_px is not None else "expose_exit", cancel)

    def pull_end_off_strand(self, observation, end, cancel):
        return self._act("end_pull", cancel)

    def dilate(self, observation, state, *, partial, near_knot, partial_pull_m, wiggle, cancel):
        self.dilations.append({"near_knot": near_knot, "pull_m": partial_pull_m, "wiggle": wiggle})
        return self._act("partial_dilation" if partial else "dilation", cancel)

    def separate_endpoints(self, observation, state, cancel):
        return self._act("separation", cancel)

    def map_action(self, state, action, *, by):
        self.mapped.append((action, by))
        from manipulation.demonstration_mapping import MappedAction

        arc = action.pick.arc_m
        hold = None if action.hold is None else (action.hold.at.arc_m, 1.0)
        return MappedAction(
            pick_px=(arc, 1.0),
            place_px=(arc + action.along_m, 1.0 + action.across_m),
            pick_arc_m=arc,
            arm=action.arm,
            lift_m=action.lift_m,
            hold_px=hold,
            hold_lift_m=None if action.hold is None else action.hold.lift_m,
        )

    def pick_and_place(self, observation, state, mapped, cancel):
        self.placed.append(mapped)
        return self._act("pick_and_place", cancel)

    def hold_slide_m(self, observation, state, mapped):
        return self.hold_slides.pop(0) if self.hold_slides else 0.0

    def carry_moved_aside(self, mapped, away_m):
        from manipulation.demonstration_mapping import carry_moved_aside

        return carry_moved_aside(mapped, away_m * 1000.0)  # 1 px a mm, as the fakes' scale

    def carry_around_the_hold(self, mapped, clearance_m):
        from manipulation.demonstration_mapping import carry_around_the_hold

        return carry_around_the_hold(mapped, clearance_m * 1000.0)

    def put_back_where_it_began(self, state, first_state, *, end, arc_m, lift_m):
        from manipulation.demonstration_mapping import MappedAction

        self.put_back.append((end, state, first_state))
        return MappedAction(pick_px=(arc_m, 0.0), place_px=(arc_m, 1.0), pick_arc_m=arc_m, arm=None, lift_m=lift_m)


class ScriptedManipulation(RecordingManipulation):
    """Each move ends with the next of `outcomes` (then successes); a move's robot time passes either way."""

    def __init__(self, robot, outcomes):
        super().__init__(robot)
        self.outcomes = list(outcomes)

    def _act(self, name, cancel):
        self.calls.append(name)
        self.robot.robot_seconds += 5.0
        return self.outcomes.pop(0) if self.outcomes else Outcome()


class ListRecord:
    def __init__(self):
        self.events = []

    def event(self, event_type, **fields):
        self.events.append((event_type, fields))

    def save_observation(self, observation):
        self.events.append(("observation", {}))

    def save_state(self, observation, state):
        self.events.append(("state", {}))

    def save_picture(self, name, picture):
        self.events.append(("picture", {"name": name, "shape": picture.shape}))
