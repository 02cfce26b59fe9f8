<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt: find a door, drive to it, grasp the lever, unlatch and open it, then drive
     through the doorway (PassThrough: the leaf is felt through its lever; a push door
     whose closer pulls it shut is held open by the arm until the base is out of the leaf's
     swing, one that stays open when let go is passed with nothing held; a pull door is let
     go and watched, and passed if it stays open; one whose closer swings it shut is let come
     to rest, caught from behind by its doorway face, pushed back open and held while the
     base passes, lowered behind it).
     BehaviorTree.CPP v4: BehaviorTree.CPP's own nodes (Timeout, Sequence, Fallback,
     RetryUntilSuccessful, Inverter, SubTree) and dora-bt's; attributes are ports, literals
     or {keys} of the blackboard. Timeout counts the robot's (simulated) time.
     `dora-bt nodes` prints the TreeNodesModel for Groot2; `dora-bt check` validates. -->
<root BTCPP_format="4" main_tree_to_execute="OpenAndPass">
  <BehaviorTree ID="OpenAndPass">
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
        <!-- Open; if the grasp slips during the opening, drive back and do it again once. -->
        <Fallback name="OpenOrRegrasp">
          <SubTree ID="GraspAndOpen" name="FirstAttempt" door="{door}" fault="{fault}" target="{target}"/>
          <Sequence name="RegraspAfterSlip">
            <FaultIs name="GraspWasLost" fault="{fault}" kind="lost_grasp"/>
            <Navigate name="BackToDoor" target="{door}" distance="2.5"/>
            <SubTree ID="GraspAndOpen" name="SecondAttempt" door="{door}" fault="{fault}" target="{target}"/>
          </Sequence>
        </Fallback>
        <!-- Through the doorway; PassThrough lets go of the handle itself. -->
        <PassThrough name="PassThrough" target="{target}" door="{door}"/>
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
       unlatch, open with the adaptive law. AdaptiveOpen stops safely on the force limit. -->
  <BehaviorTree ID="GraspAndOpen">
    <Sequence name="GraspAndOpenSteps">
      <DetectHandle name="DetectHandle" frames="3" door="{door}" handle="{handle}" hinge="{hinge}" target="{target}"
                    measured="{door_close}"/>
      <!-- On arrival, the door's face is measured again: wheels that slipped on the way show. -->
      <NavigateToHandle name="ApproachHandle" target="{target}" door="{door_close}" corrected="{target}"/>
      <!-- The lever close up from the stand-off: odometry drift moves it along the face, which
           the face's plane cannot show. The target moves by what the wrist camera sees. -->
      <LookAtHandle name="LookAtHandle" target="{target}" door="{door_close}" corrected="{target}"/>
      <RetryUntilSuccessful name="RetryGrasp" num_attempts="2">
        <Grasp name="Grasp" target="{target}"/>
      </RetryUntilSuccessful>
      <Unlatch name="Unlatch" target="{target}"/>
      <AdaptiveOpen name="AdaptiveOpen" target="{target}" fault="{fault}" force_limit="80"/>
    </Sequence>
  </BehaviorTree>
</root>
