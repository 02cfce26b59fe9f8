<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Misbehaving">
  <BehaviorTree ID="Misbehaving">
    <Misbehave name="Misbehave"/>
  </BehaviorTree>
</root>
