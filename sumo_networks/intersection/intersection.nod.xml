<?xml version="1.0" encoding="UTF-8"?>
<!-- Intersection family: a signalized four-way junction C and a priority T-junction T.
     Coordinates in metres. Every approach is at least 300 m long. -->
<nodes>
    <node id="C" x="0" y="0" type="traffic_light"/>
    <node id="W" x="-500" y="0" type="dead_end"/>
    <node id="N" x="0" y="500" type="dead_end"/>
    <node id="S" x="0" y="-500" type="dead_end"/>
    <node id="T" x="600" y="0" type="priority"/>
    <node id="E" x="1100" y="0" type="dead_end"/>
    <node id="TS" x="600" y="-450" type="dead_end"/>
</nodes>
