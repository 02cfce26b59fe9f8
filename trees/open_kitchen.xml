<?xml version="1.0" encoding="UTF-8"?>
<!-- dora-bt: open a kitchen cabinet's front, a drawer or a cabinet door, by its handle.
     The mission names the front with {target_hint}, a rough point on its handle (dora-bt run with
     the kitchen scene writes it); the robot measures the face, the handle, whether the front is a
     drawer or a door and where a door's hinge is (DetectFront), and OpenFront opens it with the
     adaptive law for an unknown joint: the direction from the hand's own path, a drawer to its
     stop, a door to 90 degrees. BehaviorTree.CPP v4: its own Timeout, Sequence and
     RetryUntilSuccessful, and dora-bt's nodes. -->
<root BTCPP_format="4" main_tree_to_execute="OpenKitchenFront">
  <BehaviorTree ID="OpenKitchenFront">
    <Timeout name="MissionTimeLimit" msec="180000">
      <Sequence name="Mission">
        <NavigateToFront name="NavigateToLook" hint="{target_hint}" mode="look"/>
        <DetectFront name="DetectFront" hint="{target_hint}" frames="3" target="{front}" front="{front_measured}"/>
        <NavigateToFront name="ApproachFront" target="{front}" mode="standoff"/>
        <RetryUntilSuccessful name="RetryGrasp" num_attempts="2">
          <GraspFront name="Grasp" target="{front}"/>
        </RetryUntilSuccessful>
        <OpenFront name="OpenFront" target="{front}" force_limit="80" joint="{joint}"/>
        <ReleaseFront name="ReleaseHandle" backoff="0.1"/>
      </Sequence>
    </Timeout>
  </BehaviorTree>
  <!-- The mission's instruction, set by the application (dora-bt run) before the first tick. -->
  <TreeNodesModel>
    <SubTree ID="OpenKitchenFront">
      <input_port name="target_hint">a rough point on the target front's handle (world, m): which one to open</input_port>
    </SubTree>
  </TreeNodesModel>
</root>
