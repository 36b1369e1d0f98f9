<?xml version="1.0" encoding="UTF-8"?>
<!-- HANDLOOM's multi-cable inspection, one look and no motion: the same tree as behaviours/trees/inspect.py. -->
<root BTCPP_format="4" main_tree_to_execute="Inspection">
  <BehaviorTree ID="Inspection">
    <Sequence name="Inspection">
      <Capture name="Capture"/>
      <FindAdapters name="Find Adapters"/>
      <DetectEndpoints name="Detect Endpoints"/>
      <InspectCables name="Inspect Cables"/>
      <Fallback name="Every Adapter Traced To">
        <EveryAdapterReached name="Every Adapter Reached?"/>
        <InspectEndsAgainstStrands name="Inspect Ends Against Strands"/>
      </Fallback>
      <Fallback name="Traces Agree">
        <TracesAgree name="Traces Agree?"/>
        <RetraceDisputed name="Retrace Disputed Cables With The Other Tracer"/>
      </Fallback>
      <Fallback name="Every Adapter Reached Once">
        <EachAdapterReachedOnce name="Each Adapter Reached Once?"/>
        <TraceBack name="Trace Back From Adapters Not Reached Once"/>
      </Fallback>
      <Fallback name="Every Adapter Reached Once After Back Traces">
        <EachAdapterReachedOnce name="Each Adapter Reached Once?"/>
        <TraceBack name="Trace Back With The Other Tracer" other_tracer="true"/>
      </Fallback>
      <ReportInspection name="Report Inspection"/>
      <Fallback name="Inspection Verdict">
        <Sequence name="Every Cable At An Adapter">
          <EveryTraceAtAnAdapter name="Every Trace At An Adapter?"/>
          <EachAdapterReachedOnce name="Each Adapter Reached Once?"/>
        </Sequence>
        <ReportIncomplete name="Report Cables Not At An Adapter"/>
      </Fallback>
    </Sequence>
  </BehaviorTree>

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
