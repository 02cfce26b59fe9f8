<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt: open the thesis's box lid (the door-opening scene: a 0.15 m vertical lid on a box on a
     table, hinged on one side, a small bar handle) by its handle. The mission points at the lid with
     {target_hint}, a rough point on its handle (dora-bt run with the door-opening scene writes it);
     the robot measures the lid's face (the plane the hinted handle stands off, near the hint: not the
     wall behind it, nor the table's edge below), the handle, and the lid's sides where its depth ends,
     so which side the hinge is on (DetectFront). It parks as for a pull door about that hinge, and
     OpenFront opens the lid to 90 degrees under the thesis's hinge law, scaled to the measured radius
     (law="hinge"), as the hinge-offset bench opens it on the lid. The kitchen's nodes
     (trees/open_kitchen.xml), set for a small front on its own. BehaviorTree.CPP v4: its own
     Timeout, Sequence and RetryUntilSuccessful, and dora-bt's nodes. -->
<root BTCPP_format="4" main_tree_to_execute="OpenLid">
  <BehaviorTree ID="OpenLid">
    <Timeout name="MissionTimeLimit" msec="180000">
      <Sequence name="Mission">
        <NavigateToFront name="NavigateToLook" hint="{target_hint}" mode="look"/>
        <DetectFront name="DetectLid" hint="{target_hint}" frames="3" faces="3" face_within="0.25" min_handle="0.03" edges="outline"
                     target="{front}" front="{front_measured}"/>
        <NavigateToFront name="ApproachLid" target="{front}" mode="hinge"/>
        <RetryUntilSuccessful name="RetryGrasp" num_attempts="2">
          <GraspFront name="Grasp" target="{front}"/>
        </RetryUntilSuccessful>
        <OpenFront name="OpenLid" target="{front}" force_limit="80" law="hinge" joint="{joint}"/>
        <ReleaseFront name="ReleaseHandle" backoff="0.1"/>
      </Sequence>
    </Timeout>
  </BehaviorTree>
  <!-- The mission's instruction, set by the application (dora-bt run) before the first tick. -->
  <TreeNodesModel>
    <SubTree ID="OpenLid">
      <input_port name="target_hint">a rough point on the lid's handle (world, m): which one to open</input_port>
    </SubTree>
  </TreeNodesModel>
</root>
