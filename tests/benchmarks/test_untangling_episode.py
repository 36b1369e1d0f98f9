"""An episode row is read off the session's summary, the same way for a fresh run and a recovered one."""

import json

import pytest

from benchmarks.untangling import episode_of


def _summary(tmp_path, said_untangled, unknotted, closures):
    (tmp_path / "events.jsonl").write_text(json.dumps({"type": "failure", "kind": "precondition", "code": "no_endpoints"}) + "\n")
    return {
        "tree_succeeded": said_untangled,
        "ground_truth_unknotted": unknotted,
        "ground_truth_closures": closures,
        "result": "success" if said_untangled else "precondition/no_endpoints",
        "actions": [{}, {}, {}],
        "robot_seconds": 90.0,
        "wall_seconds": 200.0,
        "scene": "D3",
        "seed": 2004,
        "folder": str(tmp_path),
    }


@pytest.mark.parametrize(
    "said_untangled, unknotted, closures, outcome, knots_left",
    [
        (True, True, ["0_1"], "success", 0),
        (True, False, ["3_1"], "false_termination", 1),
        (False, True, ["0_1"], "unverified", 0),
        (False, False, ["3_1#6_3"], "not_untied", 2),
        (False, False, [None], "not_untied", None),
    ],
)
def test_outcome_and_knots_left_come_from_the_summary(tmp_path, said_untangled, unknotted, closures, outcome, knots_left):
    episode = episode_of("untangle", 15.0, 2, _summary(tmp_path, said_untangled, unknotted, closures), "some CPU")
    assert (episode.tier, episode.seed, episode.actions, episode.robot_minutes) == ("D3", 2004, 3, 1.5)
    assert (episode.outcome, episode.knots_left, episode.machine) == (outcome, knots_left, "some CPU")
    assert episode.failures == {"precondition/no_endpoints": 1}
