<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,140.00" convBoundary="0.00,0.00,3400.00,740.00" origBoundary="0.00,-140.00,3400.00,600.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="33.33" length="0.29" shape="1599.81,148.00 1599.71,148.00"/>
        <lane id=":B_0_1" index="1" speed="33.33" length="0.29" shape="1600.00,144.81 1599.71,144.80"/>
        <lane id=":B_0_2" index="2" speed="33.33" length="0.29" shape="1600.19,141.61 1599.71,141.60"/>
    </edge>
    <edge id=":B_3" function="internal">
        <lane id=":B_3_0" index="0" speed="33.33" length="0.88" shape="1599.71,132.00 1600.78,132.03"/>
        <lane id=":B_3_1" index="1" speed="33.33" length="0.88" shape="1599.71,135.20 1600.58,135.23"/>
        <lane id=":B_3_2" index="2" speed="33.33" length="0.88" shape="1599.71,138.40 1600.39,138.42"/>
    </edge>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="33.33" length="0.88" shape="2600.29,748.00 2599.22,747.97"/>
        <lane id=":C_0_1" index="1" speed="33.33" length="0.88" shape="2600.29,744.80 2599.42,744.77"/>
        <lane id=":C_0_2" index="2" speed="33.33" length="0.88" shape="2600.29,741.60 2599.61,741.58"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="33.33" length="0.29" shape="2600.19,732.00 2600.29,732.00"/>
        <lane id=":C_3_1" index="1" speed="33.33" length="0.29" shape="2600.00,735.19 2600.29,735.20"/>
        <lane id=":C_3_2" index="2" speed="33.33" length="0.29" shape="2599.81,738.39 2600.29,738.40"/>
    </edge>
    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" speed="33.33" length="8.40" shape="766.69,148.00 758.29,148.00"/>
        <lane id=":M_0_1" index="1" speed="33.33" length="8.40" shape="766.69,144.80 758.29,144.80"/>
        <lane id=":M_0_2" index="2" speed="33.33" length="8.40" shape="766.69,141.60 758.29,141.60"/>
    </edge>
    <edge id=":M_3" function="internal">
        <lane id=":M_3_0" index="0" speed="27.77" length="8.38" shape="758.42,127.76 760.83,128.36 762.50,128.67 764.20,128.78 766.69,128.80"/>
    </edge>
    <edge id=":M_4" function="internal">
        <lane id=":M_4_0" index="0" speed="33.33" length="8.40" shape="758.29,132.00 766.69,132.00"/>
        <lane id=":M_4_1" index="1" speed="33.33" length="8.40" shape="758.29,135.20 766.69,135.20"/>
        <lane id=":M_4_2" index="2" speed="33.33" length="8.40" shape="758.29,138.40 766.69,138.40"/>
    </edge>
    <edge id=":M2_0" function="internal">
        <lane id=":M2_0_0" index="0" speed="33.33" length="8.00" shape="1054.00,148.00 1046.00,148.00"/>
        <lane id=":M2_0_1" index="1" speed="33.33" length="8.00" shape="1054.00,144.80 1046.00,144.80"/>
        <lane id=":M2_0_2" index="2" speed="33.33" length="8.00" shape="1054.00,141.60 1046.00,141.60"/>
    </edge>
    <edge id=":M2_3" function="internal">
        <lane id=":M2_3_0" index="0" speed="33.33" length="8.20" shape="1046.00,128.80 1048.46,129.30 1050.00,130.40 1051.54,131.50 1054.00,132.00"/>
        <lane id=":M2_3_1" index="1" speed="33.33" length="8.20" shape="1046.00,132.00 1054.00,132.00"/>
        <lane id=":M2_3_2" index="2" speed="33.33" length="8.20" shape="1046.00,135.20 1054.00,135.20"/>
        <lane id=":M2_3_3" index="3" speed="33.33" length="8.20" shape="1046.00,138.40 1054.00,138.40"/>
    </edge>

    <edge id="hw_e_a" from="A" to="M" priority="5">
        <lane id="hw_e_a_0" index="0" speed="33.33" length="758.29" shape="0.00,132.00 758.29,132.00"/>
        <lane id="hw_e_a_1" index="1" speed="33.33" length="758.29" shape="0.00,135.20 758.29,135.20"/>
        <lane id="hw_e_a_2" index="2" speed="33.33" length="758.29" shape="0.00,138.40 758.29,138.40"/>
    </edge>
    <edge id="hw_e_b" from="M2" to="B" priority="5">
        <lane id="hw_e_b_0" index="0" speed="33.33" length="545.71" shape="1054.00,132.00 1599.71,132.00"/>
        <lane id="hw_e_b_1" index="1" speed="33.33" length="545.71" shape="1054.00,135.20 1599.71,135.20"/>
        <lane id="hw_e_b_2" index="2" speed="33.33" length="545.71" shape="1054.00,138.40 1599.71,138.40"/>
    </edge>
    <edge id="hw_e_c" from="C" to="D" priority="5">
        <lane id="hw_e_c_0" index="0" speed="33.33" length="799.71" shape="2600.29,732.00 3400.00,732.00"/>
        <lane id="hw_e_c_1" index="1" speed="33.33" length="799.71" shape="2600.29,735.20 3400.00,735.20"/>
        <lane id="hw_e_c_2" index="2" speed="33.33" length="799.71" shape="2600.29,738.40 3400.00,738.40"/>
    </edge>
    <edge id="hw_e_curve" from="B" to="C" priority="5" shape="1600.00,140.00 1671.37,144.35 1736.00,156.80 1794.62,176.45 1848.00,202.40 1896.88,233.75 1942.00,269.60 1984.12,309.05 2024.00,351.20 2062.38,395.15 2100.00,440.00 2137.63,484.85 2176.00,528.80 2215.88,570.95 2258.00,610.40 2303.12,646.25 2352.00,677.60 2405.38,703.55 2464.00,723.20 2528.62,735.65 2600.00,740.00">
        <lane id="hw_e_curve_0" index="0" speed="33.33" length="1213.06" shape="1600.78,132.03 1672.37,136.40 1738.04,149.05 1797.65,169.03 1851.92,195.41 1901.54,227.23 1947.23,263.54 1989.77,303.38 2029.92,345.82 2068.46,389.95 2106.13,434.86 2143.71,479.65 2181.92,523.42 2221.53,565.28 2263.23,604.34 2307.78,639.73 2355.92,670.61 2408.41,696.13 2466.04,715.45 2529.62,727.70 2600.19,732.00"/>
        <lane id="hw_e_curve_1" index="1" speed="33.33" length="1213.06" shape="1600.58,135.23 1671.97,139.58 1737.22,152.15 1796.44,172.00 1850.35,198.21 1899.68,229.84 1945.14,265.96 1987.51,305.65 2027.55,347.97 2066.03,392.03 2103.68,436.92 2141.28,481.73 2179.55,525.57 2219.27,567.55 2261.14,606.76 2305.92,642.34 2354.35,673.41 2407.20,699.10 2465.22,718.55 2529.22,730.88 2600.00,735.19"/>
        <lane id="hw_e_curve_2" index="2" speed="33.33" length="1213.06" shape="1600.39,138.42 1671.57,142.76 1736.41,155.25 1795.23,174.97 1848.78,201.00 1897.81,232.45 1943.05,268.39 1985.25,307.92 2025.18,350.12 2063.60,394.11 2101.23,438.97 2138.85,483.81 2177.18,527.72 2217.01,569.82 2259.05,609.19 2304.05,644.95 2352.78,676.20 2405.99,702.07 2464.41,721.65 2528.82,734.06 2599.81,738.39"/>
    </edge>
    <edge id="hw_e_merge" from="M" to="M2" priority="5">
        <lane id="hw_e_merge_0" index="0" speed="33.33" length="279.31" shape="766.69,128.80 1046.00,128.80"/>
        <lane id="hw_e_merge_1" index="1" speed="33.33" length="279.31" shape="766.69,132.00 1046.00,132.00"/>
        <lane id="hw_e_merge_2" index="2" speed="33.33" length="279.31" shape="766.69,135.20 1046.00,135.20"/>
        <lane id="hw_e_merge_3" index="3" speed="33.33" length="279.31" shape="766.69,138.40 1046.00,138.40"/>
    </edge>
    <edge id="hw_w_a" from="M" to="A" priority="5">
        <lane id="hw_w_a_0" index="0" speed="33.33" length="758.29" shape="758.29,148.00 0.00,148.00"/>
        <lane id="hw_w_a_1" index="1" speed="33.33" length="758.29" shape="758.29,144.80 0.00,144.80"/>
        <lane id="hw_w_a_2" index="2" speed="33.33" length="758.29" shape="758.29,141.60 0.00,141.60"/>
    </edge>
    <edge id="hw_w_b" from="B" to="M2" priority="5">
        <lane id="hw_w_b_0" index="0" speed="33.33" length="545.71" shape="1599.71,148.00 1054.00,148.00"/>
        <lane id="hw_w_b_1" index="1" speed="33.33" length="545.71" shape="1599.71,144.80 1054.00,144.80"/>
        <lane id="hw_w_b_2" index="2" speed="33.33" length="545.71" shape="1599.71,141.60 1054.00,141.60"/>
    </edge>
    <edge id="hw_w_c" from="D" to="C" priority="5">
        <lane id="hw_w_c_0" index="0" speed="33.33" length="799.71" shape="3400.00,748.00 2600.29,748.00"/>
        <lane id="hw_w_c_1" index="1" speed="33.33" length="799.71" shape="3400.00,744.80 2600.29,744.80"/>
        <lane id="hw_w_c_2" index="2" speed="33.33" length="799.71" shape="3400.00,741.60 2600.29,741.60"/>
    </edge>
    <edge id="hw_w_curve" from="C" to="B" priority="5" shape="2600.00,740.00 2528.62,735.65 2464.00,723.20 2405.38,703.55 2352.00,677.60 2303.12,646.25 2258.00,610.40 2215.88,570.95 2176.00,528.80 2137.63,484.85 2100.00,440.00 2062.38,395.15 2024.00,351.20 1984.12,309.05 1942.00,269.60 1896.88,233.75 1848.00,202.40 1794.62,176.45 1736.00,156.80 1671.37,144.35 1600.00,140.00">
        <lane id="hw_w_curve_0" index="0" speed="33.33" length="1213.06" shape="2599.22,747.97 2527.62,743.60 2461.96,730.95 2402.35,710.97 2348.08,684.59 2298.46,652.77 2252.77,616.46 2210.23,576.62 2170.08,534.18 2131.55,490.05 2093.87,445.14 2056.30,400.35 2018.08,356.58 1978.47,314.72 1936.77,275.66 1892.22,240.27 1844.08,209.39 1791.59,183.87 1733.96,164.55 1670.37,152.30 1599.81,148.00"/>
        <lane id="hw_w_curve_1" index="1" speed="33.33" length="1213.06" shape="2599.42,744.77 2528.02,740.42 2462.78,727.85 2403.56,708.00 2349.65,681.79 2300.32,650.16 2254.86,614.04 2212.49,574.35 2172.45,532.03 2133.98,487.97 2096.32,443.08 2058.73,398.27 2020.45,354.43 1980.73,312.45 1938.86,273.24 1894.08,237.66 1845.65,206.59 1792.80,180.90 1734.78,161.45 1670.77,149.12 1600.00,144.81"/>
        <lane id="hw_w_curve_2" index="2" speed="33.33" length="1213.06" shape="2599.61,741.58 2528.42,737.24 2463.59,724.75 2404.77,705.03 2351.22,679.00 2302.19,647.55 2256.95,611.61 2214.75,572.08 2174.82,529.88 2136.41,485.89 2098.77,441.03 2061.16,396.19 2022.82,352.28 1982.99,310.18 1940.95,270.81 1895.95,235.05 1847.22,203.80 1794.01,177.93 1735.59,158.35 1671.17,145.94 1600.19,141.61"/>
    </edge>
    <edge id="hw_w_merge" from="M2" to="M" priority="5">
        <lane id="hw_w_merge_0" index="0" speed="33.33" length="279.31" shape="1046.00,148.00 766.69,148.00"/>
        <lane id="hw_w_merge_1" index="1" speed="33.33" length="279.31" shape="1046.00,144.80 766.69,144.80"/>
        <lane id="hw_w_merge_2" index="2" speed="33.33" length="279.31" shape="1046.00,141.60 766.69,141.60"/>
    </edge>
    <edge id="ramp_in" from="R" to="M" priority="2">
        <lane id="ramp_in_0" index="0" speed="22.22" length="524.22" shape="250.39,-1.55 758.42,127.76"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="140.00" incLanes="hw_w_a_0 hw_w_a_1 hw_w_a_2" intLanes="" shape="0.00,140.00 0.00,149.60 0.00,140.00"/>
    <junction id="B" type="priority" x="1600.00" y="140.00" incLanes="hw_w_curve_0 hw_w_curve_1 hw_w_curve_2 hw_e_b_0 hw_e_b_1 hw_e_b_2" intLanes=":B_0_0 :B_0_1 :B_0_2 :B_3_0 :B_3_1 :B_3_2" shape="1599.71,149.60 1600.88,130.44 1599.71,130.40">
        <request index="0" response="000000" foes="000000" cont="0"/>
        <request index="1" response="000000" foes="000000" cont="0"/>
        <request index="2" response="000000" foes="000000" cont="0"/>
        <request index="3" response="000000" foes="000000" cont="0"/>
        <request index="4" response="000000" foes="000000" cont="0"/>
        <request index="5" response="000000" foes="000000" cont="0"/>
    </junction>
    <junction id="C" type="priority" x="2600.00" y="740.00" incLanes="hw_w_c_0 hw_w_c_1 hw_w_c_2 hw_e_curve_0 hw_e_curve_1 hw_e_curve_2" intLanes=":C_0_0 :C_0_1 :C_0_2 :C_3_0 :C_3_1 :C_3_2" shape="2600.29,749.60 2600.29,730.40 2599.12,749.56">
        <request index="0" response="000000" foes="000000" cont="0"/>
        <request index="1" response="000000" foes="000000" cont="0"/>
        <request index="2" response="000000" foes="000000" cont="0"/>
        <request index="3" response="000000" foes="000000" cont="0"/>
        <request index="4" response="000000" foes="000000" cont="0"/>
        <request index="5" response="000000" foes="000000" cont="0"/>
    </junction>
    <junction id="D" type="dead_end" x="3400.00" y="740.00" incLanes="hw_e_c_0 hw_e_c_1 hw_e_c_2" intLanes="" shape="3400.00,740.00 3400.00,730.40 3400.00,740.00"/>
    <junction id="M" type="priority" x="800.00" y="140.00" incLanes="hw_w_merge_0 hw_w_merge_1 hw_w_merge_2 ramp_in_0 hw_e_a_0 hw_e_a_1 hw_e_a_2" intLanes=":M_0_0 :M_0_1 :M_0_2 :M_3_0 :M_4_0 :M_4_1 :M_4_2" shape="766.69,149.60 766.69,127.20 763.74,127.16 762.70,127.07 761.68,126.90 760.45,126.63 758.81,126.21 758.02,129.31 758.29,130.40 758.29,149.60">
        <request index="0" response="0000000" foes="0000000" cont="0"/>
        <request index="1" response="0000000" foes="0000000" cont="0"/>
        <request index="2" response="0000000" foes="0000000" cont="0"/>
        <request index="3" response="0000000" foes="0000000" cont="0"/>
        <request index="4" response="0000000" foes="0000000" cont="0"/>
        <request index="5" response="0000000" foes="0000000" cont="0"/>
        <request index="6" response="0000000" foes="0000000" cont="0"/>
    </junction>
    <junction id="M2" type="priority" x="1050.00" y="140.00" incLanes="hw_w_b_0 hw_w_b_1 hw_w_b_2 hw_e_merge_0 hw_e_merge_1 hw_e_merge_2 hw_e_merge_3" intLanes=":M2_0_0 :M2_0_1 :M2_0_2 :M2_3_0 :M2_3_1 :M2_3_2 :M2_3_3" shape="1054.00,149.60 1054.00,130.40 1050.97,129.57 1049.03,128.03 1047.79,127.44 1046.00,127.20 1046.00,149.60">
        <request index="0" response="0000000" foes="0000000" cont="0"/>
        <request index="1" response="0000000" foes="0000000" cont="0"/>
        <request index="2" response="0000000" foes="0000000" cont="0"/>
        <request index="3" response="0010000" foes="0010000" cont="0"/>
        <request index="4" response="0000000" foes="0001000" cont="0"/>
        <request index="5" response="0000000" foes="0000000" cont="0"/>
        <request index="6" response="0000000" foes="0000000" cont="0"/>
    </junction>
    <junction id="R" type="dead_end" x="250.00" y="0.00" incLanes="" intLanes="" shape="250.00,0.00 250.79,-3.10"/>

    <connection from="hw_e_a" to="hw_e_merge" fromLane="0" toLane="1" via=":M_4_0" dir="s" state="M"/>
    <connection from="hw_e_a" to="hw_e_merge" fromLane="1" toLane="2" via=":M_4_1" dir="s" state="M"/>
    <connection from="hw_e_a" to="hw_e_merge" fromLane="2" toLane="3" via=":M_4_2" dir="s" state="M"/>
    <connection from="hw_e_b" to="hw_e_curve" fromLane="0" toLane="0" via=":B_3_0" dir="s" state="M"/>
    <connection from="hw_e_b" to="hw_e_curve" fromLane="1" toLane="1" via=":B_3_1" dir="s" state="M"/>
    <connection from="hw_e_b" to="hw_e_curve" fromLane="2" toLane="2" via=":B_3_2" dir="s" state="M"/>
    <connection from="hw_e_curve" to="hw_e_c" fromLane="0" toLane="0" via=":C_3_0" dir="s" state="M"/>
    <connection from="hw_e_curve" to="hw_e_c" fromLane="1" toLane="1" via=":C_3_1" dir="s" state="M"/>
    <connection from="hw_e_curve" to="hw_e_c" fromLane="2" toLane="2" via=":C_3_2" dir="s" state="M"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="0" toLane="0" via=":M2_3_0" dir="s" state="m"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="1" toLane="0" via=":M2_3_1" dir="s" state="M"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="2" toLane="1" via=":M2_3_2" dir="s" state="M"/>
    <connection from="hw_e_merge" to="hw_e_b" fromLane="3" toLane="2" via=":M2_3_3" dir="s" state="M"/>
    <connection from="hw_w_b" to="hw_w_merge" fromLane="0" toLane="0" via=":M2_0_0" dir="s" state="M"/>
    <connection from="hw_w_b" to="hw_w_merge" fromLane="1" toLane="1" via=":M2_0_1" dir="s" state="M"/>
    <connection from="hw_w_b" to="hw_w_merge" fromLane="2" toLane="2" via=":M2_0_2" dir="s" state="M"/>
    <connection from="hw_w_c" to="hw_w_curve" fromLane="0" toLane="0" via=":C_0_0" dir="s" state="M"/>
    <connection from="hw_w_c" to="hw_w_curve" fromLane="1" toLane="1" via=":C_0_1" dir="s" state="M"/>
    <connection from="hw_w_c" to="hw_w_curve" fromLane="2" toLane="2" via=":C_0_2" dir="s" state="M"/>
    <connection from="hw_w_curve" to="hw_w_b" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>
    <connection from="hw_w_curve" to="hw_w_b" fromLane="1" toLane="1" via=":B_0_1" dir="s" state="M"/>
    <connection from="hw_w_curve" to="hw_w_b" fromLane="2" toLane="2" via=":B_0_2" dir="s" state="M"/>
    <connection from="hw_w_merge" to="hw_w_a" fromLane="0" toLane="0" via=":M_0_0" dir="s" state="M"/>
    <connection from="hw_w_merge" to="hw_w_a" fromLane="1" toLane="1" via=":M_0_1" dir="s" state="M"/>
    <connection from="hw_w_merge" to="hw_w_a" fromLane="2" toLane="2" via=":M_0_2" dir="s" state="M"/>
    <connection from="ramp_in" to="hw_e_merge" fromLane="0" toLane="0" via=":M_3_0" dir="s" state="M"/>

    <connection from=":B_0" to="hw_w_b" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="hw_w_b" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B_0" to="hw_w_b" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":B_3" to="hw_e_curve" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_3" to="hw_e_curve" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B_3" to="hw_e_curve" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":C_0" to="hw_w_curve" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_0" to="hw_w_curve" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_0" to="hw_w_curve" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":C_3" to="hw_e_c" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_3" to="hw_e_c" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_3" to="hw_e_c" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":M_0" to="hw_w_a" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_0" to="hw_w_a" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":M_0" to="hw_w_a" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":M_3" to="hw_e_merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_4" to="hw_e_merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":M_4" to="hw_e_merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":M_4" to="hw_e_merge" fromLane="2" toLane="3" dir="s" state="M"/>
    <connection from=":M2_0" to="hw_w_merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M2_0" to="hw_w_merge" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":M2_0" to="hw_w_merge" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":M2_3" to="hw_e_b" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M2_3" to="hw_e_b" fromLane="1" toLane="0" dir="s" state="M"/>
    <connection from=":M2_3" to="hw_e_b" fromLane="2" toLane="1" dir="s" state="M"/>
    <connection from=":M2_3" to="hw_e_b" fromLane="3" toLane="2" dir="s" state="M"/>

</net>
