<?xml version="1.0" encoding="UTF-8"?>
<!-- HANDLOOM's untangling flowchart alone (the baseline): the same tree as behaviours/trees/handloom.py.
     Unstick is this robot's, not the paper's. {session.*} values come from the session's config. -->
<root BTCPP_format="4" main_tree_to_execute="Handloom">
  <BehaviorTree ID="Handloom">
    <SessionTimeLimit name="Untangling Session" limit_minutes="{session.max_minutes}">
      <CycleLimit name="Until Untangled" max_cycles="{session.max_cycles}">
        <Sequence name="Untangling Cycle">
          <StartCycle name="Start Cycle"/>
          <RecoverArms name="Recover Arms"/>
          <RetryUntilSuccessful name="Retry Capture" num_attempts="3">
            <Capture name="Capture"/>
          </RetryUntilSuccessful>
          <Fallback name="Find Endpoints">
            <DetectEndpoints name="Detect Endpoints"/>
            <Sequence name="Perturb And Look Again">
              <PerturbAnywhere name="Perturb"/>
              <AlwaysFailure name="Look Again"/>
            </Sequence>
          </Fallback>
          <EstimateState name="Trace" knot_rule="heuristic" retry_from_other_end="false"/>
          <SubTree ID="RespondToTrace"/>
          <IsUntangled name="Untangled?"/>
        </Sequence>
      </CycleLimit>
    </SessionTimeLimit>
  </BehaviorTree>

  <BehaviorTree ID="RespondToTrace">
    <Fallback name="Respond To Trace">
      <Sequence name="Unstick">
        <MovesStalled name="Moves Stalled?" limit="{session.stalled_moves_before_perturbing}"/>
        <ForceSuccess name="Unsticking Perturbation Done">
          <PerturbTangle name="Unsticking Perturbation"/>
        </ForceSuccess>
      </Sequence>
      <Sequence name="Expose">
        <TraceEndedBy name="Trace Left Workspace?" end="EDGE"/>
        <ForceSuccess name="Exposure Move Done">
          <Expose name="Exposure Move"/>
        </ForceSuccess>
      </Sequence>
      <Sequence name="Loosen">
        <TraceEndedBy name="Trace Retraced?" end="RETRACE"/>
        <ForceSuccess name="Partial Dilation Done">
          <Dilate name="Partial Dilation" partial="true"/>
        </ForceSuccess>
      </Sequence>
      <Sequence name="Untie">
        <KnotFound name="Knot Found?" rule="heuristic"/>
        <ForceSuccess name="Cage-Pinch Dilation Done">
          <Dilate name="Cage-Pinch Dilation" partial="false"/>
        </ForceSuccess>
      </Sequence>
      <SubTree ID="Verify"/>
    </Fallback>
  </BehaviorTree>

  <BehaviorTree ID="Verify">
    <ForceSuccess name="Verify Done">
      <Sequence name="Verify">
        <SeparateEndpoints name="Endpoint Separation"/>
        <RetryUntilSuccessful name="Retry Second Look" num_attempts="3">
          <Capture name="Second Look"/>
        </RetryUntilSuccessful>
        <DetectEndpoints name="Detect Endpoints Again"/>
        <EstimateState name="Trace Again" knot_rule="heuristic" retry_from_other_end="false"/>
        <NoKnotOnCompleteTrace name="No Knot On Complete Trace?" rule="heuristic" whole_trace="false"/>
        <MarkUntangled name="Mark Untangled"/>
      </Sequence>
    </ForceSuccess>
  </BehaviorTree>

  <!-- What editors (Groot2) show of our nodes: behaviours.trees.from_xml.tree_nodes_model(). -->
  <TreeNodesModel>
    <Decorator ID="SessionTimeLimit">
      <input_port name="limit_minutes" type="double" />
    </Decorator>
    <Decorator ID="CycleLimit">
      <input_port name="max_cycles" type="int" />
    </Decorator>
    <Action ID="StartCycle" />
    <Action ID="RecoverArms" />
    <Decorator ID="RetryAfterRobotFault" />
    <Action ID="Capture" />
    <Action ID="DetectEndpoints" />
    <Action ID="FindHiddenEnds" />
    <Action ID="EstimateState">
      <input_port name="knot_rule" type="std::string">one of invariants, heuristic</input_port>
      <input_port name="retry_from_other_end" type="bool" />
    </Action>
    <Action ID="MarkUntangled" />
    <Action ID="PerturbAnywhere" />
    <Action ID="BringExitingCableIn" />
    <Action ID="PullEndOffStrand" />
    <Action ID="PerturbTangle" />
    <Action ID="PerturbCrowdedStrands" />
    <Action ID="PerturbUntracedCable" />
    <Action ID="Expose" />
    <Action ID="Dilate">
      <input_port name="partial" type="bool" />
      <input_port name="near_knot" type="bool" />
      <input_port name="escalate" type="bool" />
    </Action>
    <Action ID="SeparateEndpoints" />
    <Condition ID="TraceEndedBy">
      <input_port name="end" type="std::string">one of ENDPOINT, EDGE, RETRACE, FINISHED</input_port>
    </Condition>
    <Condition ID="FarEndByLength" />
    <Condition ID="KnotFound">
      <input_port name="rule" type="std::string">one of invariants, heuristic</input_port>
    </Condition>
    <Condition ID="TraceSkippedCable" />
    <Condition ID="UntracedCableInView" />
    <Condition ID="NoKnotOnCompleteTrace">
      <input_port name="rule" type="std::string">one of invariants, heuristic</input_port>
      <input_port name="whole_trace" type="bool" />
      <input_port name="far_end_by_length" type="bool" />
    </Condition>
    <Condition ID="RetracedWithoutKnot">
      <input_port name="rule" type="std::string">one of invariants, heuristic</input_port>
    </Condition>
    <Condition ID="SameLookAsLast">
      <input_port name="move" type="std::string">one of partial_dilation, cage_pinch_dilation</input_port>
    </Condition>
    <Condition ID="MovesStalled">
      <input_port name="limit" type="int" />
    </Condition>
    <Condition ID="IsUntangled" />
    <Action ID="FindAdapters" />
    <Action ID="InspectCables" />
    <Condition ID="EveryAdapterReached" />
    <Action ID="InspectEndsAgainstStrands" />
    <Condition ID="TracesAgree" />
    <Action ID="RetraceDisputed" />
    <Action ID="TraceBack">
      <input_port name="other_tracer" type="bool" />
    </Action>
    <Action ID="ReportInspection" />
    <Condition ID="EveryTraceAtAnAdapter" />
    <Condition ID="EachAdapterReachedOnce" />
    <Action ID="ReportIncomplete" />
    <Decorator ID="StartOverWhereTheLoopWasPulledOut" />
    <Condition ID="FirstReplay" />
    <Action ID="PutBackWhereItBegan">
      <input_port name="end" type="std::string">one of free, adapter</input_port>
      <input_port name="arc_m" type="double" />
      <input_port name="lift_m" type="double" />
    </Action>
    <Decorator ID="ReplayDemonstration">
      <input_port name="demonstration" type="std::string" />
    </Decorator>
    <Action ID="FindTargetCable" />
    <Action ID="FindTargetCableFromEndAgainstStrand" />
    <Action ID="FindTargetCableFromItsAdapter" />
    <Condition ID="NoCandidateAtAnAdapter" />
    <Action ID="TraceTargetCable" />
    <Condition ID="RobotFaultInterruptedAction" />
    <Condition ID="ShowsCrossingsAfterAction" />
    <Condition ID="MatchesDemonstration" />
    <Condition ID="ShowsDemonstratedKnot" />
    <Action ID="RememberTheCableAsTheReplayBegan" />
    <Action ID="MapAction" />
    <Action ID="PlaceAsOnTheFirstLook" />
    <Action ID="PlaceWhereTheFirstTryAimed" />
    <Action ID="CarryAsideForTheHold">
      <input_port name="hold_within_m" type="double" />
      <input_port name="slide_up_to_m" type="double" />
      <input_port name="carry_aside_m" type="double" />
    </Action>
    <Action ID="CarryAroundTheHold">
      <input_port name="clearance_m" type="double" />
      <input_port name="up_to_m" type="double" />
      <input_port name="step_m" type="double" />
    </Action>
    <Action ID="PickAndPlace" />
  </TreeNodesModel>
</root>
