<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,1400.00,0.00" origBoundary="0.00,0.00,1400.00,0.00" projParameter="!"/>

    <edge id=":B0_0" function="internal">
        <lane id=":B0_0_0" index="0" speed="27.78" length="0.10" shape="700.00,8.00 700.00,8.00"/>
        <lane id=":B0_0_1" index="1" speed="27.78" length="0.10" shape="700.00,4.80 700.00,4.80"/>
        <lane id=":B0_0_2" index="2" speed="27.78" length="0.10" shape="700.00,1.60 700.00,1.60"/>
    </edge>
    <edge id=":B0_3" function="internal">
        <lane id=":B0_3_0" index="0" speed="27.78" length="0.10" shape="700.00,-8.00 700.00,-8.00"/>
        <lane id=":B0_3_1" index="1" speed="27.78" length="0.10" shape="700.00,-4.80 700.00,-4.80"/>
        <lane id=":B0_3_2" index="2" speed="27.78" length="0.10" shape="700.00,-1.60 700.00,-1.60"/>
    </edge>

    <edge id="A0B0" from="A0" to="B0" priority="-1">
        <lane id="A0B0_0" index="0" speed="27.78" length="700.00" shape="0.00,-8.00 700.00,-8.00"/>
        <lane id="A0B0_1" index="1" speed="27.78" length="700.00" shape="0.00,-4.80 700.00,-4.80"/>
        <lane id="A0B0_2" index="2" speed="27.78" length="700.00" shape="0.00,-1.60 700.00,-1.60"/>
    </edge>
    <edge id="B0A0" from="B0" to="A0" priority="-1">
        <lane id="B0A0_0" index="0" speed="27.78" length="700.00" shape="700.00,8.00 0.00,8.00"/>
        <lane id="B0A0_1" index="1" speed="27.78" length="700.00" shape="700.00,4.80 0.00,4.80"/>
        <lane id="B0A0_2" index="2" speed="27.78" length="700.00" shape="700.00,1.60 0.00,1.60"/>
    </edge>
    <edge id="B0C0" from="B0" to="C0" priority="-1">
        <lane id="B0C0_0" index="0" speed="27.78" length="700.00" shape="700.00,-8.00 1400.00,-8.00"/>
        <lane id="B0C0_1" index="1" speed="27.78" length="700.00" shape="700.00,-4.80 1400.00,-4.80"/>
        <lane id="B0C0_2" index="2" speed="27.78" length="700.00" shape="700.00,-1.60 1400.00,-1.60"/>
    </edge>
    <edge id="C0B0" from="C0" to="B0" priority="-1">
        <lane id="C0B0_0" index="0" speed="27.78" length="700.00" shape="1400.00,8.00 700.00,8.00"/>
        <lane id="C0B0_1" index="1" speed="27.78" length="700.00" shape="1400.00,4.80 700.00,4.80"/>
        <lane id="C0B0_2" index="2" speed="27.78" length="700.00" shape="1400.00,1.60 700.00,1.60"/>
    </edge>

    <junction id="A0" type="dead_end" x="0.00" y="0.00" incLanes="B0A0_0 B0A0_1 B0A0_2" intLanes="" shape="0.00,0.00 0.00,9.60 0.00,0.00"/>
    <junction id="B0" type="priority" x="700.00" y="0.00" incLanes="C0B0_0 C0B0_1 C0B0_2 A0B0_0 A0B0_1 A0B0_2" intLanes=":B0_0_0 :B0_0_1 :B0_0_2 :B0_3_0 :B0_3_1 :B0_3_2" shape="700.00,9.60 700.00,-9.60 700.00,9.60">
        <request index="0" response="000000" foes="000000" cont="0"/>
        <request index="1" response="000000" foes="000000" cont="0"/>
        <request index="2" response="000000" foes="000000" cont="0"/>
        <request index="3" response="000000" foes="000000" cont="0"/>
        <request index="4" response="000000" foes="000000" cont="0"/>
        <request index="5" response="000000" foes="000000" cont="0"/>
    </junction>
    <junction id="C0" type="dead_end" x="1400.00" y="0.00" incLanes="B0C0_0 B0C0_1 B0C0_2" intLanes="" shape="1400.00,0.00 1400.00,-9.60 1400.00,0.00"/>

    <connection from="A0B0" to="B0C0" fromLane="0" toLane="0" via=":B0_3_0" dir="s" state="M"/>
    <connection from="A0B0" to="B0C0" fromLane="1" toLane="1" via=":B0_3_1" dir="s" state="M"/>
    <connection from="A0B0" to="B0C0" fromLane="2" toLane="2" via=":B0_3_2" dir="s" state="M"/>
    <connection from="C0B0" to="B0A0" fromLane="0" toLane="0" via=":B0_0_0" dir="s" state="M"/>
    <connection from="C0B0" to="B0A0" fromLane="1" toLane="1" via=":B0_0_1" dir="s" state="M"/>
    <connection from="C0B0" to="B0A0" fromLane="2" toLane="2" via=":B0_0_2" dir="s" state="M"/>

    <connection from=":B0_0" to="B0A0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_0" to="B0A0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_0" to="B0A0" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":B0_3" to="B0C0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B0_3" to="B0C0" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B0_3" to="B0C0" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
