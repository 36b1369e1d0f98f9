"""Trees from XML files: each shipped file builds its Python factory's tree, and a bad file gets one clear error."""

import xml.etree.ElementTree as ET
from pathlib import Path

import py_trees
import pytest
from fakes import ScriptedPerception, state
from py_trees.common import Status

from behaviours.ticking import tick_until_done
from behaviours.trees import TREE_FACTORIES, create_tree, is_tree_file
from behaviours.trees.from_xml import TreeFileError, load_tree_file, tree_nodes_model
from config import load_config
from manipulation.demonstration import Demonstration, DemonstrationAction, DemonstrationError, TracePosition, save_demonstration

XML = Path(__file__).resolve().parents[2] / "behaviours" / "trees" / "xml"
SHIPPED = ("handloom", "inspect", "tie-knot", "untangle")
NOT_PARAMETERS = {"name", "qualified_name", "feedback_message"}


def structure(node: py_trees.behaviour.Behaviour) -> tuple:
    """What makes two trees the same tree: each node's class, name, parameters (memory flags included) and children in order."""
    parameters = {
        key: value
        for key, value in vars(node).items()
        if not key.startswith("_") and key not in NOT_PARAMETERS and isinstance(value, bool | int | float | str)
    }
    return type(node), node.name, parameters, [structure(child) for child in node.children]


def first_difference(a: tuple, b: tuple, path: str = "") -> str | None:
    """Where two structures part, for a readable assertion message."""
    here = f"{path}/{a[1]}"
    if a[:3] != b[:3]:
        return f"{here}: {a[:3]} != {b[:3]}"
    if len(a[3]) != len(b[3]):
        return f"{here}: {len(a[3])} children != {len(b[3])}"
    return next((d for x, y in zip(a[3], b[3], strict=True) if (d := first_difference(x, y, here))), None)


def demonstration_file(tmp_path: Path) -> str:
    """A two-action demonstration for the tie-knot tree (the other trees ignore it)."""
    path = tmp_path / "demo.yaml"
    actions = tuple(DemonstrationAction(TracePosition(0.1 * (k + 1), k, 0.5), 0.05, 0.1, 0.05, "left", k) for k in range(2))
    save_demonstration(Demonstration(knot="3_1", replay_by="fraction", final_crossings=2, actions=actions), path)
    return str(path)


def write(tmp_path: Path, body: str, root: str = '<root BTCPP_format="4" main_tree_to_execute="Main">') -> Path:
    path = tmp_path / "tree.xml"
    path.write_text(f"{root}\n{body}\n</root>\n")
    return path


def main_tree(node: str) -> str:
    return f'<BehaviorTree ID="Main">\n{node}\n</BehaviorTree>'


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize(
    "session", [{}, {"max_cycles": 7, "max_minutes": 2.5, "stalled_moves_before_perturbing": 4}], ids=["defaults", "other-session"]
)
def test_each_shipped_file_builds_the_same_tree_as_its_factory(name, session, tmp_path):
    config = load_config(overrides={"session": {**session, "demonstration": demonstration_file(tmp_path)}})
    from_file = structure(load_tree_file(XML / f"{name}.xml", config))
    from_python = structure(TREE_FACTORIES[name](config))
    assert first_difference(from_file, from_python) is None
    assert from_file == from_python


def test_the_comparison_tells_the_trees_and_their_session_values_apart():
    config = load_config()
    other = load_config(overrides={"session": {"max_cycles": 7}})
    untangle = structure(load_tree_file(XML / "untangle.xml", config))
    assert untangle != structure(TREE_FACTORIES["handloom"](config))
    difference = first_difference(untangle, structure(TREE_FACTORIES["untangle"](other)))
    assert difference is not None and "Until Untangled" in difference and "num_failures" in difference


def test_config_references_carry_the_sessions_values_into_the_nodes():
    config = load_config(overrides={"session": {"max_cycles": 7, "max_minutes": 2.5, "stalled_moves_before_perturbing": 4}})
    nodes = {node.name: node for node in load_tree_file(XML / "untangle.xml", config).iterate()}
    assert nodes["Untangling Session"].limit_s == 150.0
    assert nodes["Until Untangled"].num_failures == 7
    assert nodes["Moves Stalled?"].limit == 4


def test_create_tree_builds_a_file_by_its_path_and_a_registered_tree_by_its_name():
    config = load_config()
    assert is_tree_file(str(XML / "untangle.xml")) and is_tree_file("missing.xml")
    assert not is_tree_file("untangle") and not is_tree_file("knit")
    assert structure(create_tree(str(XML / "handloom.xml"), config)) == structure(create_tree("handloom", config))
    with pytest.raises(ValueError, match="knit.*tree file"):
        create_tree("knit", config)


def test_a_tree_from_its_file_ticks_as_its_factorys_does(make_services):
    """A knot is dilated, then separation and a second look verify it, as test_untangle_tree shows for the factory."""
    services = make_services(ScriptedPerception(endpoints=[[(1, 1)]], states=[state(knots=1), state(), state()]))
    tree = py_trees.trees.BehaviourTree(load_tree_file(XML / "untangle.xml", load_config()))
    tree.setup(services=services)
    assert tick_until_done(tree, period_s=0.001, max_ticks=2000) == Status.SUCCESS
    assert services.manipulation.calls == ["dilation", "separation"]


@pytest.mark.parametrize("name", SHIPPED)
def test_each_shipped_file_describes_our_nodes_to_editors_as_the_registry_does(name):
    def entries(model: ET.Element) -> list:
        return [(e.tag, e.get("ID"), [(p.get("name"), p.get("type"), (p.text or "").strip()) for p in e]) for e in model]

    (shipped,) = ET.parse(XML / f"{name}.xml").getroot().iter("TreeNodesModel")
    assert entries(shipped) == entries(ET.fromstring(tree_nodes_model()))


def test_reactive_composites_restart_from_their_first_child_and_a_lone_tree_needs_no_main_tree_id(tmp_path):
    path = write(
        tmp_path,
        '<BehaviorTree ID="Only"><ReactiveSequence name="Watch"><ReactiveFallback name="Either">'
        '<IsUntangled name="Untangled?"/><AlwaysSuccess/></ReactiveFallback></ReactiveSequence></BehaviorTree>',
        root='<root BTCPP_format="4">',
    )
    root = load_tree_file(path, load_config())
    (either,) = root.children
    assert (root.name, root.memory, either.name, either.memory) == ("Watch", False, "Either", False)
    assert [child.name for child in either.children] == ["Untangled?", "AlwaysSuccess"]  # a node without a name is named by its tag


BAD_FILES = {
    "unknown node tag": (
        main_tree('<Sequence name="S">\n<Jump name="Jump Over"/>\n</Sequence>'),
        ["line 4", '<Jump name="Jump Over">', "unknown node tag"],
    ),
    "unknown attribute": (
        main_tree('<Dilate name="D" partial="true" wiggle="true"/>'),
        ["line 3", '<Dilate name="D">', "'wiggle'", "near_knot"],
    ),
    "missing attribute": (main_tree('<Dilate name="D"/>'), ['<Dilate name="D">', "missing required attribute 'partial'"]),
    "not a boolean": (main_tree('<Dilate name="D" partial="yes"/>'), ["partial='yes' is not true or false"]),
    "not an integer": (
        main_tree('<CycleLimit name="C" max_cycles="ten"><AlwaysSuccess/></CycleLimit>'),
        ['<CycleLimit name="C">', "max_cycles='ten' is not an integer"],
    ),
    "below the minimum": (main_tree('<MovesStalled name="M" limit="0"/>'), ["limit='0' is below 1"]),
    "values refused together": (
        main_tree('<CarryAsideForTheHold name="A" hold_within_m="0.02" slide_up_to_m="0.015" carry_aside_m="0.02"/>'),
        ['<CarryAsideForTheHold name="A">', "hold_within_m must lie in [0, slide_up_to_m)"],
    ),
    "not a choice": (main_tree('<KnotFound name="K" rule="fancy"/>'), ['<KnotFound name="K">', "not one of invariants, heuristic"]),
    "unknown config key": (
        main_tree('<CycleLimit name="C" max_cycles="{session.max_cycle}"><AlwaysSuccess/></CycleLimit>'),
        ["no value 'session.max_cycle'"],
    ),
    "config section": (main_tree('<MovesStalled name="M" limit="{session}"/>'), ["config value is written {section.key}"]),
    "config value of another type": (
        main_tree('<MovesStalled name="M" limit="{session.tree}"/>'),
        ["config value 'untangle' is not an integer"],
    ),
    "half a config reference": (
        main_tree('<CycleLimit name="C" max_cycles="{session.max_cycles"><AlwaysSuccess/></CycleLimit>'),
        ["config value is written {section.key}"],
    ),
    "unknown SubTree": (main_tree('<SubTree ID="Verfy"/>'), ["line 3", '<SubTree ID="Verfy">', "unknown SubTree ID 'Verfy'", "Main"]),
    "SubTree in itself": (main_tree('<Sequence name="S"><SubTree ID="Main"/></Sequence>'), ["contains itself: Main -> Main"]),
    "SubTree without ID": (main_tree("<SubTree/>"), ["<SubTree>", "missing required attribute 'ID'"]),
    "decorator of two": (
        main_tree('<Inverter name="Not">\n<AlwaysSuccess/><AlwaysFailure/></Inverter>'),
        ['<Inverter name="Not">', "exactly one child node, not 2"],
    ),
    "leaf with a child": (main_tree('<Capture name="Look"><AlwaysSuccess/></Capture>'), ["a Capture is a leaf"]),
    "empty composite": (main_tree('<Sequence name="S"/>'), ["needs one or more child nodes"]),
    "two roots in a tree": (main_tree("<AlwaysSuccess/><AlwaysFailure/>"), ['<BehaviorTree ID="Main">', "exactly one root node, not 2"]),
    "unknown main tree": (
        '<BehaviorTree ID="Other"><AlwaysSuccess/></BehaviorTree>',
        ["main_tree_to_execute='Main' is no BehaviorTree ID"],
    ),
    "duplicate tree ID": (
        main_tree("<AlwaysSuccess/>") + main_tree("<AlwaysFailure/>"),
        ["a second BehaviorTree with ID 'Main' (the first at line 2)"],
    ),
    "unsupported element": (main_tree("<AlwaysSuccess/>") + '<include path="other.xml"/>', ["<include>", "unsupported element"]),
    "malformed XML": (
        main_tree('<Sequence name="S">\n<AlwaysSuccess/>\n</Sequense>'),
        ["line 5, column 3", "malformed XML", "mismatched tag"],
    ),
}


@pytest.mark.parametrize("body, expected", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_a_bad_file_gets_one_error_naming_the_file_and_the_problem(tmp_path, body, expected):
    path = write(tmp_path, body)
    with pytest.raises(TreeFileError) as raised:
        load_tree_file(path, load_config())
    message = str(raised.value)
    assert message.startswith(f"{path}, line ")
    for fragment in expected:
        assert fragment in message


@pytest.mark.parametrize(
    "root, expected",
    [
        ('<root BTCPP_format="3" main_tree_to_execute="Main">', "BTCPP_format must be \"4\", not '3'"),
        ('<root main_tree_to_execute="Main">', 'BTCPP_format must be "4", not None'),
        ('<root BTCPP_format="4" main_tree="Main">', "unknown attribute 'main_tree'"),
    ],
)
def test_a_file_not_in_behaviortree_cpp_4s_format_is_named_so(tmp_path, root, expected):
    with pytest.raises(TreeFileError, match="line 1: <root>") as raised:
        load_tree_file(write(tmp_path, main_tree("<AlwaysSuccess/>"), root=root), load_config())
    assert expected in str(raised.value)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(TreeFileError, match=r"missing\.xml: cannot read the tree file"):
        load_tree_file(tmp_path / "missing.xml", load_config())


def test_every_registered_tree_ships_as_a_file():
    assert set(TREE_FACTORIES) == set(SHIPPED)
    assert {path.stem for path in XML.glob("*.xml")} == set(SHIPPED)


@pytest.mark.parametrize("demonstration, named", [("", "session.demonstration"), ("absent.yaml", "absent.yaml: field '<file>'")])
def test_the_tie_knot_file_reads_its_demonstration_when_built_and_names_a_missing_one(demonstration, named):
    config = load_config(overrides={"session": {"demonstration": demonstration}})
    with pytest.raises(DemonstrationError, match=named):
        load_tree_file(XML / "tie-knot.xml", config)
