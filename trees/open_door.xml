<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt: find a door, drive to it, grasp the lever, unlatch and open it.
     BehaviorTree.CPP v4; node parameters are attributes, {keys} are blackboard entries.
     `dora-bt nodes` prints the TreeNodesModel for Groot2. -->
<root BTCPP_format="4" main_tree_to_execute="OpenDoor">
  <BehaviorTree ID="OpenDoor">
    <SimTimeout name="MissionTimeLimit" seconds="240">
      <Sequence name="Mission">
        <!-- Search: look; if no door is seen, turn left and right, ever wider, and look again. -->
        <Retry name="SearchForDoor" num_failures="12">
          <Fallback name="LookOrTurn">
            <DetectDoor name="DetectDoor" frames="3" door="{door_seen}"/>
            <Inverter name="TurnThenLookAgain">
              <TurnInPlace name="SearchTurn" angle="0.6" sweep="true"/>
            </Inverter>
          </Fallback>
        </Retry>
        <!-- A door at the image edge or seen obliquely is measured again from in front of it. -->
        <RemeasureIfAtEdge name="RemeasureIfAtEdge" door="{door_seen}" refined="{door}"/>
        <Navigate name="NavigateToDoor" target="{door}" distance="2.5"/>
        <!-- Open; if the grasp slips during the opening, drive back and do it again once. -->
        <Fallback name="OpenOrRegrasp">
          <SubTree ID="GraspAndOpen" name="FirstAttempt" door="{door}" fault="{fault}"/>
          <Sequence name="RegraspAfterSlip">
            <FaultIs name="GraspWasLost" fault="{fault}" kind="lost_grasp"/>
            <Navigate name="BackToDoor" target="{door}" distance="2.5"/>
            <SubTree ID="GraspAndOpen" name="SecondAttempt" door="{door}" fault="{fault}"/>
          </Sequence>
        </Fallback>
        <Release name="ReleaseHandle" backoff="0.15"/>
      </Sequence>
    </SimTimeout>
  </BehaviorTree>

  <!-- Re-detect from close up, stand off in front of the handle, grasp (retry a miss),
       unlatch, open with the adaptive law. AdaptiveOpen stops safely on the force limit. -->
  <BehaviorTree ID="GraspAndOpen">
    <Sequence name="GraspAndOpenSteps">
      <DetectHandle name="DetectHandle" frames="3" door="{door}" handle="{handle}" hinge="{hinge}" target="{target}"/>
      <NavigateToHandle name="ApproachHandle" target="{target}"/>
      <Retry name="RetryGrasp" num_failures="2">
        <Grasp name="Grasp" target="{target}"/>
      </Retry>
      <Unlatch name="Unlatch" target="{target}"/>
      <AdaptiveOpen name="AdaptiveOpen" target="{target}" fault="{fault}" force_limit="80"/>
    </Sequence>
  </BehaviorTree>
</root>
