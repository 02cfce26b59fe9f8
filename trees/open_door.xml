<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt: find a door, drive to it, grasp the lever, unlatch and open it.
     BehaviorTree.CPP v4: BehaviorTree.CPP's own nodes (Timeout, Sequence, Fallback,
     RetryUntilSuccessful, Inverter, SubTree) and dora-bt's; attributes are ports, literals
     or {keys} of the blackboard. Timeout counts the robot's (simulated) time.
     `dora-bt nodes` prints the TreeNodesModel for Groot2; `dora-bt check` validates. -->
<root BTCPP_format="4" main_tree_to_execute="OpenDoor">
  <BehaviorTree ID="OpenDoor">
    <Timeout name="MissionTimeLimit" msec="240000">
      <Sequence name="Mission">
        <!-- Search: look; if no door is seen, turn left and right, ever wider, and look
             again; after a full circle, back up a metre towards the most room the map
             shows (too close to a wall to see a door whole) and search once more. -->
        <Fallback name="FindDoor">
          <SubTree ID="SearchByTurning" name="SearchHere" door="{door_seen}" origin="{search_heading}"/>
          <Sequence name="StepBackAndSearch">
            <BackUp name="StepBack" distance="1.0" heading="{search_heading}" towards="open"/>
            <SubTree ID="SearchByTurning" name="SearchAgain" door="{door_seen}" origin="{search_heading_2}"/>
          </Sequence>
        </Fallback>
        <!-- A door at the image edge or seen obliquely is measured again from in front of it. -->
        <RemeasureIfAtEdge name="RemeasureIfAtEdge" door="{door_seen}" refined="{door}"/>
        <Navigate name="NavigateToDoor" target="{door}" distance="2.5"/>
        <!-- Open; if the grasp slips during the opening, drive back, look at the door again
             (the leaf has moved) and do it again once. A push door found ajar whose opening by
             the handle failed (a grasp missed or lost, the arm held) is pushed open by its leaf
             instead, however far open it stands now. Before either, a doorway the camera sees
             through is a door open already (a free leaf swings away from a hand that misses it). -->
        <Fallback name="OpenOrRegrasp">
          <SubTree ID="GraspAndOpen" name="FirstAttempt" door="{door}" fault="{fault}" target="{target}" door_close="{door_close}"
                   leaf_above="40"/>
          <Sequence name="PushTheLeafInstead">
            <DoorAjar name="PushDoorAjar" target="{target}" opens="push"/>
            <OpensBy name="WasByHandle" target="{target}" by="handle"/>
            <SubTree ID="BackToTheDoor" name="LeafBackToDoor" door="{door}"/>
            <Fallback name="OpenedMeanwhile">
              <DoorwayClear name="SeenThroughTheDoorway" door="{door_close}"/>
              <SubTree ID="GraspAndOpen" name="LeafAttempt" door="{door}" fault="{fault}" target="{target}" door_close="{door_close}"
                       leaf_above="0"/>
            </Fallback>
          </Sequence>
          <Sequence name="RegraspAfterSlip">
            <FaultIs name="GraspWasLost" fault="{fault}" kind="lost_grasp"/>
            <SubTree ID="BackToTheDoor" name="RegraspBackToDoor" door="{door}"/>
            <Fallback name="OpenedAfterSlip">
              <DoorwayClear name="SeenThroughAfterSlip" door="{door_close}"/>
              <SubTree ID="GraspAndOpen" name="SecondAttempt" door="{door}" fault="{fault}" target="{target}" door_close="{door_close}"
                       leaf_above="40"/>
            </Fallback>
          </Sequence>
        </Fallback>
        <Release name="ReleaseHandle" backoff="0.15"/>
      </Sequence>
    </Timeout>
  </BehaviorTree>

  <!-- Turn in 23 degree steps, left and right ever wider (a door seen at most 12 degrees
       off a view's centre fits in the 55 degree field of view), up to a full circle. -->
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

  <!-- Re-detect from close up, stand off in front of the handle, grasp (retry a miss),
       unlatch, open with the adaptive law; or push a leaf too far open to grasp.
       AdaptiveOpen and PushLeaf stop safely on the force limit. -->
  <!-- Back to the stand-off in front of the door after a failed opening: out of the doorway
       first where the robot ended in it (the planner starts nowhere near an obstacle), the arm
       folded home there, then measure the door again, its leaf where it stands now (kept as it
       was if not seen). -->
  <BehaviorTree ID="BackToTheDoor">
    <Sequence name="BackToTheDoorSteps">
      <Fallback name="DriveBack">
        <Navigate name="ToTheStandOff" target="{door}" distance="2.5"/>
        <Sequence name="OutOfTheDoorwayFirst">
          <BackUp name="BackOut" distance="0.6"/>
          <Navigate name="ThenToTheStandOff" target="{door}" distance="2.5"/>
        </Sequence>
      </Fallback>
      <Release name="FoldTheArm" backoff="0.05" home="true"/>
      <Fallback name="LookAgain">
        <DetectDoor name="DetectDoorAgain" frames="3" door="{door}"/>
        <AlwaysSuccess name="AsSeenBefore"/>
      </Fallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="GraspAndOpen">
    <Sequence name="GraspAndOpenSteps">
      <DetectHandle name="DetectHandle" frames="3" door="{door}" handle="{handle}" hinge="{hinge}" target="{target}" last="{target}"
                    measured="{door_close}" push_leaf="true" leaf_above="{leaf_above}"/>
      <!-- On arrival, the door's face is measured again: wheels that slipped on the way show. -->
      <NavigateToHandle name="ApproachHandle" target="{target}" door="{door_close}" corrected="{target}"/>
      <!-- A door is grasped by its handle; a push door left too far open to grasp it
           (DetectHandle's push_leaf) is pushed open by its leaf. -->
      <IfThenElse name="ByHandleOrLeaf">
        <OpensBy name="ByHandle" target="{target}" by="handle"/>
        <Sequence name="ByTheHandle">
          <!-- The lever close up from the stand-off: odometry drift moves it along the face, which
               the face's plane cannot show. The target moves by what the wrist camera sees. -->
          <LookAtHandle name="LookAtHandle" target="{target}" door="{door_close}" corrected="{target}"/>
          <RetryUntilSuccessful name="RetryGrasp" num_attempts="2">
            <Grasp name="Grasp" target="{target}"/>
          </RetryUntilSuccessful>
          <Unlatch name="Unlatch" target="{target}"/>
          <AdaptiveOpen name="AdaptiveOpen" target="{target}" fault="{fault}" force_limit="80"/>
        </Sequence>
        <PushLeaf name="PushLeaf" target="{target}" force_limit="80"/>
      </IfThenElse>
    </Sequence>
  </BehaviorTree>
</root>
