<?xml version="1.0" encoding="UTF-8"?>
<!-- Our untangling tree: the same tree as behaviours/trees/untangle.py (its docstring says what each rule is for).
     {session.*} values come from the session's config. -->
<root BTCPP_format="4" main_tree_to_execute="Untangle">
  <BehaviorTree ID="Untangle">
    <SessionTimeLimit name="Untangling Session" limit_minutes="{session.max_minutes}">
      <CycleLimit name="Until Untangled" max_cycles="{session.max_cycles}">
        <Sequence name="Untangling Cycle">
          <StartCycle name="Start Cycle"/>
          <RecoverArms name="Recover Arms"/>
          <RetryUntilSuccessful name="Retry Capture" num_attempts="3">
            <Capture name="Capture"/>
          </RetryUntilSuccessful>
          <SubTree ID="FindEndpoints"/>
          <EstimateState name="Trace From Either End" knot_rule="invariants" retry_from_other_end="true"/>
          <SubTree ID="RespondToTrace"/>
          <IsUntangled name="Untangled?"/>
        </Sequence>
      </CycleLimit>
    </SessionTimeLimit>
  </BehaviorTree>

  <BehaviorTree ID="FindEndpoints">
    <Fallback name="Find Endpoints">
      <DetectEndpoints name="Detect Endpoints"/>
      <Sequence name="Seek Hidden End And Look Again">
        <Sequence name="Seek Hidden End">
          <FindHiddenEnds name="Find Hidden Ends"/>
          <Fallback name="Ways To An End">
            <BringExitingCableIn name="Bring Exiting Cable In"/>
            <PullEndOffStrand name="Pull End Off Strand"/>
            <PerturbAnywhere name="Perturb Anywhere"/>
          </Fallback>
        </Sequence>
        <AlwaysFailure name="Look Again"/>
      </Sequence>
    </Fallback>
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
        <Inverter name="Not At Far End?">
          <FarEndByLength name="Far End By Length?"/>
        </Inverter>
        <ForceSuccess name="Loosen Knot Done">
          <SubTree ID="LoosenKnot"/>
        </ForceSuccess>
      </Sequence>
      <Sequence name="Untie">
        <KnotFound name="Knot Found?" rule="invariants"/>
        <ForceSuccess name="Untie Knot Done">
          <SubTree ID="UntieKnot"/>
        </ForceSuccess>
      </Sequence>
      <Sequence name="Look At Skipped">
        <TraceSkippedCable name="Trace Skipped Cable?"/>
        <ForceSuccess name="Move Skipped Cable Done">
          <Fallback name="Move Skipped Cable">
            <Sequence name="Skipped Cable In View">
              <UntracedCableInView name="Untraced Cable In View?"/>
              <ForceSuccess name="Perturb Untraced Cable Done">
                <PerturbUntracedCable name="Perturb Untraced Cable"/>
              </ForceSuccess>
            </Sequence>
            <PerturbCrowdedStrands name="Perturb Where Strands Crowd"/>
          </Fallback>
        </ForceSuccess>
      </Sequence>
      <SubTree ID="Verify"/>
    </Fallback>
  </BehaviorTree>

  <!-- A partial dilation next to the knot, escalated where it repeats one from a look the tree cannot tell from this one. -->
  <BehaviorTree ID="LoosenKnot">
    <Fallback name="Loosen Knot">
      <Sequence name="Escalate Repeated Partial Dilation">
        <SameLookAsLast name="Same Look As Last Partial Dilation?" move="partial_dilation"/>
        <Dilate name="Escalated Partial Dilation" partial="true" near_knot="true" escalate="true"/>
      </Sequence>
      <Sequence name="First Partial Dilation From This Look">
        <Inverter name="New Look?">
          <SameLookAsLast name="Same Look As Last Partial Dilation?" move="partial_dilation"/>
        </Inverter>
        <Dilate name="Partial Dilation" partial="true" near_knot="true"/>
      </Sequence>
    </Fallback>
  </BehaviorTree>

  <BehaviorTree ID="UntieKnot">
    <Fallback name="Untie Knot">
      <Sequence name="Escalate Repeated Cage-Pinch Dilation">
        <SameLookAsLast name="Same Look As Last Cage-Pinch Dilation?" move="cage_pinch_dilation"/>
        <Dilate name="Escalated Cage-Pinch Dilation" partial="false" escalate="true"/>
      </Sequence>
      <Sequence name="First Cage-Pinch Dilation From This Look">
        <Inverter name="New Look?">
          <SameLookAsLast name="Same Look As Last Cage-Pinch Dilation?" move="cage_pinch_dilation"/>
        </Inverter>
        <Dilate name="Cage-Pinch Dilation" partial="false"/>
      </Sequence>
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
        <EstimateState name="Trace Again From Either End" knot_rule="invariants" retry_from_other_end="true"/>
        <Fallback name="Verified?">
          <NoKnotOnCompleteTrace name="No Knot On Complete Trace?" rule="invariants" whole_trace="true" far_end_by_length="true"/>
          <Sequence name="Loosen And Look Again">
            <RetracedWithoutKnot name="Retraced Without Knot?" rule="invariants"/>
            <SubTree ID="LoosenKnot" name="Loosen Before Third Look"/>
            <RetryUntilSuccessful name="Retry Third Look" num_attempts="3">
              <Capture name="Third Look"/>
            </RetryUntilSuccessful>
            <DetectEndpoints name="Detect Endpoints Once More"/>
            <EstimateState name="Trace Once More From Either End" knot_rule="invariants" retry_from_other_end="true"/>
            <NoKnotOnCompleteTrace name="No Knot On Complete Trace Now?" rule="invariants" whole_trace="true" far_end_by_length="true"/>
          </Sequence>
        </Fallback>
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
