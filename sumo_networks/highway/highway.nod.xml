<?xml version="1.0" encoding="UTF-8"?>
<!-- Highway family: 3 lanes per direction, about 3.4 km, an S-curve between B and C,
     and an eastbound on-ramp (R -> M) with a 250 m acceleration lane (M -> M2). Metres. -->
<nodes>
    <node id="A" x="0" y="0" type="dead_end"/>
    <node id="R" x="250" y="-140" type="dead_end"/>
    <node id="M" x="800" y="0" type="priority"/>
    <node id="M2" x="1050" y="0" type="priority"/>
    <node id="B" x="1600" y="0" type="priority"/>
    <node id="C" x="2600" y="600" type="priority"/>
    <node id="D" x="3400" y="600" type="dead_end"/>
</nodes>
