<?xml version="1.0" encoding="UTF-8"?>
<!-- The ramp feeds the acceleration lane (lane 0 of hw_e_merge); the mainline keeps lanes 1-3.
     At M2 the acceleration lane ends and merges into lane 0 of hw_e_b. No U-turns. -->
<connections>
    <connection from="hw_e_a" to="hw_e_merge" fromLane="0" toLane="1"/>
    <connection from="hw_e_a" to="hw_e_merge" fromLane="1" toLane="2"/>
    <connection from="hw_e_a" to="hw_e_merge" fromLane="2" toLane="3"/>
    <connection from="ramp_in" to="hw_e_merge" fromLane="0" toLane="0"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="0" toLane="0"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="1" toLane="0"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="2" toLane="1"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="3" toLane="2"/>
</connections>
