<?xml version="1.0" encoding="UTF-8"?>
<!-- HANDLOOM's knot tying, one demonstration's actions replayed: the same tree as behaviours/trees/tie_knot.py. -->
<root BTCPP_format="4" main_tree_to_execute="TieKnot">
  <BehaviorTree ID="TieKnot">
    <SessionTimeLimit name="Knot Tying Session" limit_minutes="{session.max_minutes}">
      <StartOverWhereTheLoopWasPulledOut name="Start Over Where The Loop Was Pulled Out">
        <Sequence name="Tie Knot From Demonstration">
          <Fallback name="Put The Cable Back Unless This Is The First Replay">
            <FirstReplay name="First Replay Of The Demonstration?"/>
            <RetryAfterRobotFault name="Retry Putting Back After A Robot Fault">
              <Sequence name="Put The Cable Back As The Replay Began">
                <RecoverArms name="Recover Arms Before Putting Back"/>
                <Sequence name="Look Before Putting The Adapter's End Back">
                  <RetryUntilSuccessful name="Retry Capture Before Putting The Adapter's End Back" num_attempts="3">
                    <Capture name="Capture Before Putting The Adapter's End Back"/>
                  </RetryUntilSuccessful>
                  <FindAdapters name="Find Adapters Before Putting The Adapter's End Back"/>
                  <DetectEndpoints name="Detect Endpoints Before Putting The Adapter's End Back"/>
                  <Fallback name="Find Target Cable Before Putting The Adapter's End Back">
                    <FindTargetCable name="Target Cable From A Free End Before Putting The Adapter's End Back"/>
                    <Sequence name="Target Cable From An End Against A Strand Before Putting The Adapter's End Back">
                      <NoCandidateAtAnAdapter name="No Free End's Cable At An Adapter Before Putting The Adapter's End Back?"/>
                      <FindTargetCableFromEndAgainstStrand name="Trace Ends Against Strands To The Adapter Before Putting The Adapter's End Back"/>
                    </Sequence>
                    <Sequence name="Target Cable Traced Back From Its Adapter Before Putting The Adapter's End Back">
                      <NoCandidateAtAnAdapter name="No End's Cable At An Adapter Before Putting The Adapter's End Back?"/>
                      <FindTargetCableFromItsAdapter name="Trace Back From The Adapter And Forward Again Before Putting The Adapter's End Back"/>
                    </Sequence>
                  </Fallback>
                  <TraceTargetCable name="Trace Target Cable Before Putting The Adapter's End Back"/>
                </Sequence>
                <PutBackWhereItBegan name="Map The Adapter's End Back" end="adapter" arc_m="0.04" lift_m="0.03"/>
                <PickAndPlace name="Put The Adapter's End Back"/>
                <Sequence name="Look Before Putting The Free End Back">
                  <RetryUntilSuccessful name="Retry Capture Before Putting The Free End Back" num_attempts="3">
                    <Capture name="Capture Before Putting The Free End Back"/>
                  </RetryUntilSuccessful>
                  <FindAdapters name="Find Adapters Before Putting The Free End Back"/>
                  <DetectEndpoints name="Detect Endpoints Before Putting The Free End Back"/>
                  <Fallback name="Find Target Cable Before Putting The Free End Back">
                    <FindTargetCable name="Target Cable From A Free End Before Putting The Free End Back"/>
                    <Sequence name="Target Cable From An End Against A Strand Before Putting The Free End Back">
                      <NoCandidateAtAnAdapter name="No Free End's Cable At An Adapter Before Putting The Free End Back?"/>
                      <FindTargetCableFromEndAgainstStrand name="Trace Ends Against Strands To The Adapter Before Putting The Free End Back"/>
                    </Sequence>
                    <Sequence name="Target Cable Traced Back From Its Adapter Before Putting The Free End Back">
                      <NoCandidateAtAnAdapter name="No End's Cable At An Adapter Before Putting The Free End Back?"/>
                      <FindTargetCableFromItsAdapter name="Trace Back From The Adapter And Forward Again Before Putting The Free End Back"/>
                    </Sequence>
                  </Fallback>
                  <TraceTargetCable name="Trace Target Cable Before Putting The Free End Back"/>
                </Sequence>
                <PutBackWhereItBegan name="Map The Free End Back" end="free" arc_m="0.011" lift_m="0.05"/>
                <PickAndPlace name="Put The Free End Back"/>
              </Sequence>
            </RetryAfterRobotFault>
          </Fallback>
          <ReplayDemonstration name="Replay Each Demonstration Action" demonstration="{session.demonstration}">
            <RetryAfterRobotFault name="Retry Action After A Robot Fault">
              <Sequence name="Demonstration Action">
                <RecoverArms name="Recover Arms"/>
                <Sequence name="Look">
                  <RetryUntilSuccessful name="Retry Capture" num_attempts="3">
                    <Capture name="Capture"/>
                  </RetryUntilSuccessful>
                  <FindAdapters name="Find Adapters"/>
                  <DetectEndpoints name="Detect Endpoints"/>
                  <Fallback name="Find Target Cable">
                    <FindTargetCable name="Target Cable From A Free End"/>
                    <Sequence name="Target Cable From An End Against A Strand">
                      <NoCandidateAtAnAdapter name="No Free End's Cable At An Adapter?"/>
                      <FindTargetCableFromEndAgainstStrand name="Trace Ends Against Strands To The Adapter"/>
                    </Sequence>
                    <Sequence name="Target Cable Traced Back From Its Adapter">
                      <NoCandidateAtAnAdapter name="No End's Cable At An Adapter?"/>
                      <FindTargetCableFromItsAdapter name="Trace Back From The Adapter And Forward Again"/>
                    </Sequence>
                  </Fallback>
                  <TraceTargetCable name="Trace Target Cable"/>
                </Sequence>
                <Fallback name="Take The Action Unless An Interrupted Try Finished It">
                  <Sequence name="Interrupted Try Finished The Action">
                    <RobotFaultInterruptedAction name="Robot Fault Interrupted This Action?"/>
                    <ShowsCrossingsAfterAction name="Cable As Demonstrated After This Action?"/>
                  </Sequence>
                  <Sequence name="Take The Action">
                    <MatchesDemonstration name="Matches Demonstration Before Action?"/>
                    <RememberTheCableAsTheReplayBegan name="Remember The Cable As The Replay Began"/>
                    <MapAction name="Map Action"/>
                    <PlaceAsOnTheFirstLook name="Place The First Action As On The First Look After Starting Over"/>
                    <PlaceWhereTheFirstTryAimed name="Place Where The First Try Aimed"/>
                    <CarryAsideForTheHold name="Carry Aside To Hold Where Demonstrated" hold_within_m="0.007" slide_up_to_m="0.015" carry_aside_m="0.02"/>
                    <CarryAroundTheHold name="Carry Around The Hold Where The Arms Would Meet" clearance_m="0.062" up_to_m="0.102" step_m="0.01"/>
                    <PickAndPlace name="Pick And Place"/>
                  </Sequence>
                </Fallback>
              </Sequence>
            </RetryAfterRobotFault>
          </ReplayDemonstration>
          <Sequence name="Look After The Last Action">
            <RetryUntilSuccessful name="Retry Capture After The Last Action" num_attempts="3">
              <Capture name="Capture After The Last Action"/>
            </RetryUntilSuccessful>
            <FindAdapters name="Find Adapters After The Last Action"/>
            <DetectEndpoints name="Detect Endpoints After The Last Action"/>
            <Fallback name="Find Target Cable After The Last Action">
              <FindTargetCable name="Target Cable From A Free End After The Last Action"/>
              <Sequence name="Target Cable From An End Against A Strand After The Last Action">
                <NoCandidateAtAnAdapter name="No Free End's Cable At An Adapter After The Last Action?"/>
                <FindTargetCableFromEndAgainstStrand name="Trace Ends Against Strands To The Adapter After The Last Action"/>
              </Sequence>
              <Sequence name="Target Cable Traced Back From Its Adapter After The Last Action">
                <NoCandidateAtAnAdapter name="No End's Cable At An Adapter After The Last Action?"/>
                <FindTargetCableFromItsAdapter name="Trace Back From The Adapter And Forward Again After The Last Action"/>
              </Sequence>
            </Fallback>
            <TraceTargetCable name="Trace Target Cable After The Last Action"/>
          </Sequence>
          <MatchesDemonstration name="Matches Demonstration After The Last Action?"/>
          <ShowsDemonstratedKnot name="Shows The Demonstrated Knot?"/>
        </Sequence>
      </StartOverWhereTheLoopWasPulledOut>
    </SessionTimeLimit>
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
