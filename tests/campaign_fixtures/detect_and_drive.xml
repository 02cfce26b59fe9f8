<?xml version="1.0" encoding="UTF-8"?>
<!-- A cheap mission for campaign tests: look for the door once, then drive towards it. With a
     short time limit some episodes end TIME_LIMIT, and a door out of view ends FAILURE. -->
<root BTCPP_format="4" main_tree_to_execute="DetectAndDrive">
  <BehaviorTree ID="DetectAndDrive">
    <Sequence name="Mission">
      <DetectDoor name="DetectDoor" frames="1" door="{door}"/>
      <Navigate name="NavigateToDoor" target="{door}" distance="2.5"/>
    </Sequence>
  </BehaviorTree>
</root>
