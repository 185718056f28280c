<?xml version="1.0" encoding="UTF-8"?>
<!-- Mainline 120 km/h (33.33 m/s); the ramp 80 km/h (22.22 m/s).
     Eastbound (hw_e_*) and westbound (hw_w_*) share the centre line; lanes lie right of it. -->
<edges>
    <edge id="hw_e_a" from="A" to="M" numLanes="3" speed="33.33" priority="5"/>
    <edge id="ramp_in" from="R" to="M" numLanes="1" speed="22.22" priority="2"/>
    <edge id="hw_e_merge" from="M" to="M2" numLanes="4" speed="33.33" priority="5"/>
    <edge id="hw_e_b" from="M2" to="B" numLanes="3" speed="33.33" priority="5"/>
    <edge id="hw_e_curve" from="B" to="C" numLanes="3" speed="33.33" priority="5" shape="1600.00,0.00 1671.37,4.35 1736.00,16.80 1794.62,36.45 1848.00,62.40 1896.88,93.75 1942.00,129.60 1984.12,169.05 2024.00,211.20 2062.38,255.15 2100.00,300.00 2137.63,344.85 2176.00,388.80 2215.88,430.95 2258.00,470.40 2303.12,506.25 2352.00,537.60 2405.38,563.55 2464.00,583.20 2528.62,595.65 2600.00,600.00"/>
    <edge id="hw_e_c" from="C" to="D" numLanes="3" speed="33.33" priority="5"/>
    <edge id="hw_w_c" from="D" to="C" numLanes="3" speed="33.33" priority="5"/>
    <edge id="hw_w_curve" from="C" to="B" numLanes="3" speed="33.33" priority="5" shape="2600.00,600.00 2528.62,595.65 2464.00,583.20 2405.38,563.55 2352.00,537.60 2303.12,506.25 2258.00,470.40 2215.88,430.95 2176.00,388.80 2137.63,344.85 2100.00,300.00 2062.38,255.15 2024.00,211.20 1984.12,169.05 1942.00,129.60 1896.88,93.75 1848.00,62.40 1794.62,36.45 1736.00,16.80 1671.37,4.35 1600.00,0.00"/>
    <edge id="hw_w_b" from="B" to="M2" numLanes="3" speed="33.33" priority="5"/>
    <edge id="hw_w_merge" from="M2" to="M" numLanes="3" speed="33.33" priority="5"/>
    <edge id="hw_w_a" from="M" to="A" numLanes="3" speed="33.33" priority="5"/>
</edges>
