"""Trees from BehaviorTree.CPP-style XML files (`--tree path.xml`), built from a registry of our behaviours.

The format is BehaviorTree.CPP 4's, so the files open in its editors (Groot2):

    <root BTCPP_format="4" main_tree_to_execute="Untangle">
      <BehaviorTree ID="Untangle">
        <SessionTimeLimit name="Untangling Session" limit_minutes="{session.max_minutes}"> ... </SessionTimeLimit>
      </BehaviorTree>
      <TreeNodesModel> ... </TreeNodesModel>   (what editors show of our nodes: `tree_nodes_model()`; not read)
    </root>

Each element is a node of `NODE_TYPES` by its tag; `name` is the node's name (the tag where it has
none), every other attribute one of the node's parameters, typed. A value `{section.key}` is read
from the session's config (`{session.max_cycles}`), so a file keeps no copy of a setting.
`<Sequence>` and `<Fallback>` keep their place among running children as BehaviorTree.CPP's do
(py_trees' memory=True); `<ReactiveSequence>` and `<ReactiveFallback>` re-tick from the first
(memory=False). `<SubTree ID="X" name="N"/>` puts tree X's root in its place, named N if given.

Why not py_trees 2.6's experimental `py_trees.parsers.behaviour_tree_xml`: it builds only classes
that derive from its `PortsMixin` and passes each constructor `behaviour_class_name=`, which our
behaviours (plain py_trees behaviours with declared blackboard keys) do not take; it prefixes each
node's name with its parents' ("Untangling Cycle.Capture"), so it cannot build the same tree as
our factories (nor the same snapshots); it refuses a `{...}` value on any attribute that is not a
blackboard port, so a constructor parameter cannot come from the config; and a bad file surfaces
as a bare KeyError, AssertionError or ParseError without the file's name or the node's line. This reader is the stdlib's: expat feeding an ElementTree builder,
which keeps each element's line for the error messages.
"""

from __future__ import annotations

import dataclasses
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

import py_trees
from py_trees.composites import Selector, Sequence
from py_trees.decorators import FailureIsSuccess, Inverter, Retry

from behaviours.conditions import (
    FarEndByLength,
    IsUntangled,
    KnotFound,
    MarkUntangled,
    MovesStalled,
    NoKnotOnCompleteTrace,
    RetracedWithoutKnot,
    SameLookAsLast,
    StartCycle,
    TraceEndedBy,
    TraceSkippedCable,
    UntracedCableInView,
)
from behaviours.failures import RetryAfterRobotFault
from behaviours.manipulation_actions import (
    BringExitingCableIn,
    Dilate,
    Expose,
    PerturbAnywhere,
    PerturbCrowdedStrands,
    PerturbTangle,
    PerturbUntracedCable,
    PullEndOffStrand,
    RecoverArms,
    SeparateEndpoints,
)
from behaviours.perception_actions import Capture, DetectEndpoints, EstimateState, FindHiddenEnds
from behaviours.session_limits import CycleLimit, SessionTimeLimit
from behaviours.trees.inspect import (
    EachAdapterReachedOnce,
    EveryAdapterReached,
    EveryTraceAtAnAdapter,
    FindAdapters,
    InspectCables,
    InspectEndsAgainstStrands,
    ReportIncomplete,
    ReportInspection,
    RetraceDisputed,
    TraceBack,
    TracesAgree,
)
from behaviours.trees.tie_knot import (
    CarryAroundTheHold,
    CarryAsideForTheHold,
    FindTargetCable,
    FindTargetCableFromEndAgainstStrand,
    FindTargetCableFromItsAdapter,
    FirstReplay,
    MapAction,
    MatchesDemonstration,
    NoCandidateAtAnAdapter,
    PickAndPlace,
    PlaceAsOnTheFirstLook,
    PlaceWhereTheFirstTryAimed,
    PutBackWhereItBegan,
    RememberTheCableAsTheReplayBegan,
    ReplayDemonstration,
    RobotFaultInterruptedAction,
    ShowsCrossingsAfterAction,
    ShowsDemonstratedKnot,
    StartOverWhereTheLoopWasPulledOut,
    TraceTargetCable,
)
from config import AppConfig
from config.loader import KIND_NAMES
from manipulation.demonstration_mapping import CABLE_ENDS
from perception.topology import KNOT_RULES
from perception.tracing.result import TraceEnd

Behaviour = py_trees.behaviour.Behaviour


class TreeFileError(ValueError):
    """A tree file that cannot be built; the message names the file, the line and the node or attribute."""


@dataclass(frozen=True)
class Attribute:
    """One parameter of a node as the file writes it: a literal of `kind` or a `{section.key}` of the config."""

    kind: type  # bool, int, float or str
    required: bool = True
    choices: tuple[str, ...] = ()
    minimum: float | None = None


@dataclass(frozen=True)
class NodeType:
    """How a tag becomes a behaviour: `build(name=, [child= | children=,] **attributes)`."""

    build: Callable[..., Behaviour]
    category: str  # BehaviorTree.CPP's: Action, Condition (no child), Decorator (one), Control (one or more)
    attributes: Mapping[str, Attribute] = field(default_factory=dict)


KNOT_RULE = Attribute(str, choices=KNOT_RULES)
FLAG = Attribute(bool, required=False)
REPEATABLE_MOVES = ("partial_dilation", "cage_pinch_dilation")  # the primitives of `Dilate`, the moves that set /last_move


def _retry(name: str, child: Behaviour, num_attempts: int) -> Retry:
    return Retry(name, child, num_failures=num_attempts)


def _session_time_limit(name: str, child: Behaviour, limit_minutes: float) -> SessionTimeLimit:
    return SessionTimeLimit(name, child, limit_s=60.0 * limit_minutes)


BT_CPP_NODES: dict[str, NodeType] = {
    "Sequence": NodeType(lambda name, children: Sequence(name, memory=True, children=children), "Control"),
    "ReactiveSequence": NodeType(lambda name, children: Sequence(name, memory=False, children=children), "Control"),
    "Fallback": NodeType(lambda name, children: Selector(name, memory=True, children=children), "Control"),
    "ReactiveFallback": NodeType(lambda name, children: Selector(name, memory=False, children=children), "Control"),
    "Inverter": NodeType(Inverter, "Decorator"),
    "ForceSuccess": NodeType(FailureIsSuccess, "Decorator"),
    "RetryUntilSuccessful": NodeType(_retry, "Decorator", {"num_attempts": Attribute(int, minimum=1)}),
    "AlwaysSuccess": NodeType(py_trees.behaviours.Success, "Action"),
    "AlwaysFailure": NodeType(py_trees.behaviours.Failure, "Action"),
}

OUR_NODES: dict[str, NodeType] = {
    "SessionTimeLimit": NodeType(_session_time_limit, "Decorator", {"limit_minutes": Attribute(float, minimum=0.0)}),
    "CycleLimit": NodeType(CycleLimit, "Decorator", {"max_cycles": Attribute(int, minimum=1)}),
    "StartCycle": NodeType(StartCycle, "Action"),
    "RecoverArms": NodeType(RecoverArms, "Action"),
    "RetryAfterRobotFault": NodeType(RetryAfterRobotFault, "Decorator"),
    "Capture": NodeType(Capture, "Action"),
    "DetectEndpoints": NodeType(DetectEndpoints, "Action"),
    "FindHiddenEnds": NodeType(FindHiddenEnds, "Action"),
    "EstimateState": NodeType(EstimateState, "Action", {"knot_rule": KNOT_RULE, "retry_from_other_end": Attribute(bool)}),
    "MarkUntangled": NodeType(MarkUntangled, "Action"),
    "PerturbAnywhere": NodeType(PerturbAnywhere, "Action"),
    "BringExitingCableIn": NodeType(BringExitingCableIn, "Action"),
    "PullEndOffStrand": NodeType(PullEndOffStrand, "Action"),
    "PerturbTangle": NodeType(PerturbTangle, "Action"),
    "PerturbCrowdedStrands": NodeType(PerturbCrowdedStrands, "Action"),
    "PerturbUntracedCable": NodeType(PerturbUntracedCable, "Action"),
    "Expose": NodeType(Expose, "Action"),
    "Dilate": NodeType(Dilate, "Action", {"partial": Attribute(bool), "near_knot": FLAG, "escalate": FLAG}),
    "SeparateEndpoints": NodeType(SeparateEndpoints, "Action"),
    "TraceEndedBy": NodeType(TraceEndedBy, "Condition", {"end": Attribute(str, choices=tuple(end.name for end in TraceEnd))}),
    "FarEndByLength": NodeType(FarEndByLength, "Condition"),
    "KnotFound": NodeType(KnotFound, "Condition", {"rule": KNOT_RULE}),
    "TraceSkippedCable": NodeType(TraceSkippedCable, "Condition"),
    "UntracedCableInView": NodeType(UntracedCableInView, "Condition"),
    "NoKnotOnCompleteTrace": NodeType(
        NoKnotOnCompleteTrace, "Condition", {"rule": KNOT_RULE, "whole_trace": Attribute(bool), "far_end_by_length": FLAG}
    ),
    "RetracedWithoutKnot": NodeType(RetracedWithoutKnot, "Condition", {"rule": KNOT_RULE}),
    "SameLookAsLast": NodeType(SameLookAsLast, "Condition", {"move": Attribute(str, choices=REPEATABLE_MOVES)}),
    "MovesStalled": NodeType(MovesStalled, "Condition", {"limit": Attribute(int, minimum=1)}),
    "IsUntangled": NodeType(IsUntangled, "Condition"),
    "FindAdapters": NodeType(FindAdapters, "Action"),
    "InspectCables": NodeType(InspectCables, "Action"),
    "EveryAdapterReached": NodeType(EveryAdapterReached, "Condition"),
    "InspectEndsAgainstStrands": NodeType(InspectEndsAgainstStrands, "Action"),
    "TracesAgree": NodeType(TracesAgree, "Condition"),
    "RetraceDisputed": NodeType(RetraceDisputed, "Action"),
    "TraceBack": NodeType(TraceBack, "Action", {"other_tracer": FLAG}),
    "ReportInspection": NodeType(ReportInspection, "Action"),
    "EveryTraceAtAnAdapter": NodeType(EveryTraceAtAnAdapter, "Condition"),
    "EachAdapterReachedOnce": NodeType(EachAdapterReachedOnce, "Condition"),
    "ReportIncomplete": NodeType(ReportIncomplete, "Action"),
    "StartOverWhereTheLoopWasPulledOut": NodeType(StartOverWhereTheLoopWasPulledOut, "Decorator"),
    "FirstReplay": NodeType(FirstReplay, "Condition"),
    "PutBackWhereItBegan": NodeType(
        PutBackWhereItBegan,
        "Action",
        {"end": Attribute(str, choices=CABLE_ENDS), "arc_m": Attribute(float, minimum=0.0), "lift_m": Attribute(float, minimum=0.0)},
    ),
    "ReplayDemonstration": NodeType(ReplayDemonstration, "Decorator", {"demonstration": Attribute(str)}),
    "FindTargetCable": NodeType(FindTargetCable, "Action"),
    "FindTargetCableFromEndAgainstStrand": NodeType(FindTargetCableFromEndAgainstStrand, "Action"),
    "FindTargetCableFromItsAdapter": NodeType(FindTargetCableFromItsAdapter, "Action"),
    "NoCandidateAtAnAdapter": NodeType(NoCandidateAtAnAdapter, "Condition"),
    "TraceTargetCable": NodeType(TraceTargetCable, "Action"),
    "RobotFaultInterruptedAction": NodeType(RobotFaultInterruptedAction, "Condition"),
    "ShowsCrossingsAfterAction": NodeType(ShowsCrossingsAfterAction, "Condition"),
    "MatchesDemonstration": NodeType(MatchesDemonstration, "Condition"),
    "ShowsDemonstratedKnot": NodeType(ShowsDemonstratedKnot, "Condition"),
    "RememberTheCableAsTheReplayBegan": NodeType(RememberTheCableAsTheReplayBegan, "Action"),
    "MapAction": NodeType(MapAction, "Action"),
    "PlaceAsOnTheFirstLook": NodeType(PlaceAsOnTheFirstLook, "Action"),
    "PlaceWhereTheFirstTryAimed": NodeType(PlaceWhereTheFirstTryAimed, "Action"),
    "CarryAsideForTheHold": NodeType(
        CarryAsideForTheHold,
        "Action",
        {
            "hold_within_m": Attribute(float, minimum=0.0),
            "slide_up_to_m": Attribute(float, minimum=0.0),
            "carry_aside_m": Attribute(float, minimum=0.0),
        },
    ),
    "CarryAroundTheHold": NodeType(
        CarryAroundTheHold,
        "Action",
        {
            "clearance_m": Attribute(float, minimum=0.0),
            "up_to_m": Attribute(float, minimum=0.0),
            "step_m": Attribute(float, minimum=0.0),
        },
    ),
    "PickAndPlace": NodeType(PickAndPlace, "Action"),
}

NODE_TYPES: dict[str, NodeType] = {**BT_CPP_NODES, **OUR_NODES}

CONFIG_REFERENCE = re.compile(r"\{([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)\}")
SUBTREE_ATTRIBUTES = ("ID", "name", "_autoremap")  # _autoremap (Groot2 writes it) changes nothing: no node has ports
_MODEL_TYPES = {bool: "bool", int: "int", float: "double", str: "std::string"}


def load_tree_file(path: str | Path, config: AppConfig) -> Behaviour:
    """The main tree of the file at `path`, its `{section.key}` values read from `config`; TreeFileError on a bad file."""
    path = Path(path)
    document, lines = _parse(path)
    reader = _Reader(path, config, lines)
    trees = reader.behaviour_trees(document)
    return reader.tree(reader.main_tree_id(document, trees), trees, opened=())


def tree_nodes_model() -> str:
    """The <TreeNodesModel> element that tells BehaviorTree.CPP editors our nodes and their ports (shipped files carry it)."""
    model = ET.Element("TreeNodesModel")
    for tag, node_type in OUR_NODES.items():
        entry = ET.SubElement(model, node_type.category, ID=tag)
        for name, attribute in node_type.attributes.items():
            port = ET.SubElement(entry, "input_port", name=name, type=_MODEL_TYPES[attribute.kind])
            port.text = f"one of {', '.join(attribute.choices)}" if attribute.choices else None
    ET.indent(model)
    return ET.tostring(model, encoding="unicode")


def _parse(path: Path) -> tuple[ET.Element, dict[ET.Element, int]]:
    """The document and the line each element starts on (ElementTree's own parser keeps no lines)."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise TreeFileError(f"{path}: cannot read the tree file ({error.strerror})") from None
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate()
    lines: dict[ET.Element, int] = {}

    def start(tag: str, attributes: dict[str, str]) -> None:
        lines[builder.start(tag, attributes)] = parser.CurrentLineNumber

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    try:
        parser.Parse(data, True)
    except expat.ExpatError as error:
        raise TreeFileError(
            f"{path}, line {error.lineno}, column {error.offset + 1}: malformed XML ({expat.ErrorString(error.code)})"
        ) from None
    return builder.close(), lines


class _Reader:
    """Builds behaviours from one file's elements; every problem is a TreeFileError at the element's line."""

    def __init__(self, path: Path, config: AppConfig, lines: dict[ET.Element, int]):
        self.path, self.config, self.lines = path, config, lines

    def error(self, element: ET.Element, problem: str) -> TreeFileError:
        name = element.get("ID") or element.get("name")
        where = f'<{element.tag} {"ID" if "ID" in element.attrib else "name"}="{name}">' if name else f"<{element.tag}>"
        return TreeFileError(f"{self.path}, line {self.lines[element]}: {where}: {problem}")

    def behaviour_trees(self, document: ET.Element) -> dict[str, ET.Element]:
        """Each <BehaviorTree> of the document by ID, after checking the document is BehaviorTree.CPP 4's."""
        if document.tag != "root":
            raise self.error(document, 'the document must be <root BTCPP_format="4" main_tree_to_execute="...">')
        self.check_attributes(document, ("BTCPP_format", "main_tree_to_execute"))
        if document.get("BTCPP_format") != "4":
            raise self.error(document, f'BTCPP_format must be "4", not {document.get("BTCPP_format")!r}')
        trees: dict[str, ET.Element] = {}
        for element in document:
            if element.tag == "TreeNodesModel":
                continue
            if element.tag != "BehaviorTree":
                raise self.error(element, "unsupported element: <root> holds <BehaviorTree> and <TreeNodesModel> elements only")
            self.check_attributes(element, ("ID",))
            tree_id = element.get("ID")
            if not tree_id:
                raise self.error(element, "missing required attribute 'ID'")
            if tree_id in trees:
                raise self.error(element, f"a second BehaviorTree with ID {tree_id!r} (the first at line {self.lines[trees[tree_id]]})")
            if len(element) != 1:
                raise self.error(element, f"a BehaviorTree holds exactly one root node, not {len(element)}")
            trees[tree_id] = element
        if not trees:
            raise self.error(document, "no <BehaviorTree> in the file")
        return trees

    def main_tree_id(self, document: ET.Element, trees: dict[str, ET.Element]) -> str:
        main = document.get("main_tree_to_execute")
        if main is None and len(trees) == 1:
            return next(iter(trees))
        if main is None:
            raise self.error(document, f"missing main_tree_to_execute: which of {', '.join(trees)} runs?")
        if main not in trees:
            raise self.error(document, f"main_tree_to_execute={main!r} is no BehaviorTree ID of the file ({', '.join(trees)})")
        return main

    def tree(self, tree_id: str, trees: dict[str, ET.Element], opened: tuple[str, ...], name: str | None = None) -> Behaviour:
        (root,) = trees[tree_id]
        return self.node(root, trees, (*opened, tree_id), name)

    def node(self, element: ET.Element, trees: dict[str, ET.Element], opened: tuple[str, ...], name: str | None = None) -> Behaviour:
        """The behaviour of `element`; `opened` are the BehaviorTree IDs it lies in, `name` replaces its own."""
        if element.tag == "SubTree":
            return self.subtree(element, trees, opened, name)
        node_type = NODE_TYPES.get(element.tag)
        if node_type is None:
            raise self.error(element, f"unknown node tag; known: {', '.join(sorted(NODE_TYPES))}, SubTree")
        values = self.values(element, node_type)
        children = [self.node(child, trees, opened) for child in element]
        name = name or element.get("name") or element.tag
        if node_type.category == "Control":
            if not children:
                raise self.error(element, f"a {element.tag} needs one or more child nodes")
            return node_type.build(name=name, children=children, **values)
        if node_type.category == "Decorator":
            if len(children) != 1:
                raise self.error(element, f"a {element.tag} decorates exactly one child node, not {len(children)}")
            return node_type.build(name=name, child=children[0], **values)
        if children:
            raise self.error(element, f"a {element.tag} is a leaf and takes no child nodes")
        try:
            return node_type.build(name=name, **values)
        except ValueError as error:  # values each fine alone that the node refuses together
            raise self.error(element, str(error)) from None

    def subtree(self, element: ET.Element, trees: dict[str, ET.Element], opened: tuple[str, ...], name: str | None) -> Behaviour:
        self.check_attributes(element, SUBTREE_ATTRIBUTES)
        tree_id = element.get("ID")
        if tree_id is None:
            raise self.error(element, "missing required attribute 'ID'")
        if tree_id not in trees:
            raise self.error(element, f"unknown SubTree ID {tree_id!r}; the file declares: {', '.join(trees)}")
        if tree_id in opened:
            raise self.error(element, f"SubTree {tree_id!r} contains itself: {' -> '.join((*opened, tree_id))}")
        return self.tree(tree_id, trees, opened, name or element.get("name"))

    def check_attributes(self, element: ET.Element, allowed: tuple[str, ...]) -> None:
        for key in element.attrib:
            if key not in allowed:
                raise self.error(element, f"unknown attribute {key!r}; <{element.tag}> takes: {', '.join(allowed)}")

    def values(self, element: ET.Element, node_type: NodeType) -> dict[str, object]:
        self.check_attributes(element, ("name", *node_type.attributes))
        values = {}
        for key, attribute in node_type.attributes.items():
            if key in element.attrib:
                values[key] = self.value(element, key, attribute)
            elif attribute.required:
                raise self.error(element, f"missing required attribute {key!r} ({KIND_NAMES[attribute.kind]})")
        return values

    def value(self, element: ET.Element, key: str, attribute: Attribute):
        text = element.attrib[key]
        reference = CONFIG_REFERENCE.fullmatch(text)
        if reference is not None:
            value = self.config_value(element, key, reference.group(1), attribute)
        elif "{" in text or "}" in text:
            raise self.error(element, f"attribute {key}={text!r}: a config value is written {{section.key}}, e.g. {{session.max_cycles}}")
        else:
            value = _literal(text, attribute.kind)
            if value is None:
                raise self.error(element, f"attribute {key}={text!r} is not {KIND_NAMES[attribute.kind]}")
        if attribute.choices and value not in attribute.choices:
            raise self.error(element, f"attribute {key}={text!r} is not one of {', '.join(attribute.choices)}")
        if attribute.minimum is not None and value < attribute.minimum:
            raise self.error(element, f"attribute {key}={text!r} is below {attribute.minimum:g}")
        return value

    def config_value(self, element: ET.Element, key: str, dotted: str, attribute: Attribute):
        value = self.config
        for part in dotted.split("."):
            if not dataclasses.is_dataclass(value) or part not in {f.name for f in dataclasses.fields(value)}:
                raise self.error(element, f"attribute {key}='{{{dotted}}}': the config has no value {dotted!r}")
            value = getattr(value, part)
        fits = isinstance(value, attribute.kind) and not (isinstance(value, bool) and attribute.kind is not bool)
        if attribute.kind is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        if not fits:
            raise self.error(element, f"attribute {key}='{{{dotted}}}': config value {value!r} is not {KIND_NAMES[attribute.kind]}")
        return value


def _literal(text: str, kind: type):
    """`text` as a value of `kind` (booleans as BehaviorTree.CPP writes them: true, false), or None."""
    if kind is bool:
        return {"true": True, "false": False}.get(text)
    if kind is str:
        return text
    try:
        value = kind(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None
