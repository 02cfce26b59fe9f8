<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt's open_door mission with a user's node: knock (once, on the first attempt)
     before grasping the handle. ../README.md says how to run and test it. -->
<root BTCPP_format="4" main_tree_to_execute="KnockThenOpen">
  <BehaviorTree ID="KnockThenOpen">
    <Timeout name="MissionTimeLimit" msec="240000">
      <Sequence name="Mission">
        <Script name="NotYetKnocked" code="knocked := false"/>
        <SubTree ID="SearchByTurning" name="Search" door="{door_seen}" origin="{search_heading}"/>
        <RemeasureIfAtEdge name="RemeasureIfAtEdge" door="{door_seen}" refined="{door}"/>
        <Navigate name="NavigateToDoor" target="{door}" distance="2.5"/>
        <Fallback name="OpenOrRegrasp">
          <SubTree ID="GraspAndOpen" name="FirstAttempt" door="{door}" fault="{fault}" knocked="{knocked}"/>
          <Sequence name="RegraspAfterSlip">
            <FaultIs name="GraspWasLost" fault="{fault}" kind="lost_grasp"/>
            <Navigate name="BackToDoor" target="{door}" distance="2.5"/>
            <SubTree ID="GraspAndOpen" name="SecondAttempt" door="{door}" fault="{fault}" knocked="{knocked}"/>
          </Sequence>
        </Fallback>
        <Release name="ReleaseHandle" backoff="0.15"/>
      </Sequence>
    </Timeout>
  </BehaviorTree>

  <BehaviorTree ID="SearchByTurning">
    <RetryUntilSuccessful name="SearchSweep" num_attempts="16">
      <Fallback name="LookOrTurn">
        <DetectDoor name="DetectDoor" frames="3" door="{door}"/>
        <Inverter name="TurnThenLookAgain">
          <TurnInPlace name="SearchTurn" angle="0.4" sweep="true" origin="{origin}"/>
        </Inverter>
      </Fallback>
    </RetryUntilSuccessful>
  </BehaviorTree>

  <!-- Knock is skipped once it has succeeded: _skipIf and _onSuccess are scripts on the
       subtree's blackboard, whose {knocked} is the main tree's. -->
  <BehaviorTree ID="GraspAndOpen">
    <Sequence name="GraspAndOpenSteps">
      <DetectHandle name="DetectHandle" frames="3" door="{door}" target="{target}"/>
      <NavigateToHandle name="ApproachHandle" target="{target}"/>
      <KnockBeforeOpening name="Knock" target="{target}" knocks="3" _skipIf="knocked" _onSuccess="knocked := true"/>
      <RetryUntilSuccessful name="RetryGrasp" num_attempts="2">
        <Grasp name="Grasp" target="{target}"/>
      </RetryUntilSuccessful>
      <Unlatch name="Unlatch" target="{target}"/>
      <AdaptiveOpen name="AdaptiveOpen" target="{target}" fault="{fault}" force_limit="80"/>
    </Sequence>
  </BehaviorTree>
</root>
