<?xml version="1.0" encoding="UTF-8"?>
<!-- Arterials: 2 lanes per direction, 60 km/h (16.67 m/s).
     The T-junction's stem (ts2t / t2ts) is a minor road: 1 lane, 50 km/h, lower priority. -->
<edges>
    <edge id="w2c" from="W" to="C" numLanes="2" speed="16.67" priority="3"/>
    <edge id="c2w" from="C" to="W" numLanes="2" speed="16.67" priority="3"/>
    <edge id="n2c" from="N" to="C" numLanes="2" speed="16.67" priority="3"/>
    <edge id="c2n" from="C" to="N" numLanes="2" speed="16.67" priority="3"/>
    <edge id="s2c" from="S" to="C" numLanes="2" speed="16.67" priority="3"/>
    <edge id="c2s" from="C" to="S" numLanes="2" speed="16.67" priority="3"/>
    <edge id="c2t" from="C" to="T" numLanes="2" speed="16.67" priority="3"/>
    <edge id="t2c" from="T" to="C" numLanes="2" speed="16.67" priority="3"/>
    <edge id="t2e" from="T" to="E" numLanes="2" speed="16.67" priority="3"/>
    <edge id="e2t" from="E" to="T" numLanes="2" speed="16.67" priority="3"/>
    <edge id="ts2t" from="TS" to="T" numLanes="1" speed="13.89" priority="1"/>
    <edge id="t2ts" from="T" to="TS" numLanes="1" speed="13.89" priority="1"/>
</edges>
