"""Every blackboard key the trees use, in one place, so behaviours declare exactly these."""

OBSERVATION = "/observation"  # hardware.interfaces.Observation, the latest capture
ENDPOINTS = "/endpoints"  # tuple of (x, y) endpoint pixels, best first
HIDDEN_ENDS = "/hidden_ends"  # behaviours.perception_actions.HiddenEnds: where a look with no free end may find one
STATE = "/cable_state"  # perception.state.CableState of the latest trace
FAILURE = "/failure"  # behaviours.failures.FailureReason of the latest failure
UNTANGLED = "/untangled"  # bool: the verify branch saw no knot on a complete trace
CYCLE = "/cycle"  # int: untangling cycles started
ACTIONS = "/actions"  # list of dicts: every manipulation attempted, with its outcome
STALLED = "/stalled_moves"  # int: moves in a row that left the cable as it was (refused, or the grasp missed)
LAST_MOVE = "/last_move"  # behaviours.manipulation_actions.LastMove of the last executed move, or None
ROBOT_FAULT_RETRIES = "/robot_fault_retries"  # int: times the step under Retry After A Robot Fault was taken again since it began

ALL = (OBSERVATION, ENDPOINTS, HIDDEN_ENDS, STATE, FAILURE, UNTANGLED, CYCLE, ACTIONS, STALLED, LAST_MOVE, ROBOT_FAULT_RETRIES)


def reset_blackboard() -> None:
    """Clear the process-wide blackboard and set the values a session starts from."""
    import py_trees

    py_trees.blackboard.Blackboard.clear()
    py_trees.blackboard.Blackboard.set(CYCLE, 0)
    py_trees.blackboard.Blackboard.set(UNTANGLED, False)
    py_trees.blackboard.Blackboard.set(ACTIONS, [])
    py_trees.blackboard.Blackboard.set(STALLED, 0)
    py_trees.blackboard.Blackboard.set(LAST_MOVE, None)
    py_trees.blackboard.Blackboard.set(ROBOT_FAULT_RETRIES, 0)
