<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="500.00,500.00" convBoundary="0.00,0.00,1600.00,1000.00" origBoundary="-500.00,-500.00,1100.00,500.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="6.51" length="9.03" shape="495.20,510.40 494.85,507.95 493.80,506.20 492.05,505.15 489.60,504.80"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" speed="16.67" length="20.80" shape="495.20,510.40 495.20,489.60"/>
        <lane id=":C_1_1" index="1" speed="16.67" length="20.80" shape="498.40,510.40 498.40,489.60"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" speed="9.26" length="5.01" shape="498.40,510.40 499.11,505.44"/>
    </edge>
    <edge id=":C_16" function="internal">
        <lane id=":C_16_0" index="0" speed="9.26" length="14.34" shape="499.11,505.44 499.15,505.15 501.40,501.40 505.15,499.15 510.40,498.40"/>
    </edge>
    <edge id=":C_4" function="internal">
        <lane id=":C_4_0" index="0" speed="6.51" length="9.03" shape="510.40,504.80 507.95,505.15 506.20,506.20 505.15,507.95 504.80,510.40"/>
    </edge>
    <edge id=":C_5" function="internal">
        <lane id=":C_5_0" index="0" speed="16.67" length="20.80" shape="510.40,504.80 489.60,504.80"/>
        <lane id=":C_5_1" index="1" speed="16.67" length="20.80" shape="510.40,501.60 489.60,501.60"/>
    </edge>
    <edge id=":C_7" function="internal">
        <lane id=":C_7_0" index="0" speed="9.26" length="5.01" shape="510.40,501.60 505.44,500.89"/>
    </edge>
    <edge id=":C_17" function="internal">
        <lane id=":C_17_0" index="0" speed="9.26" length="14.34" shape="505.44,500.89 505.15,500.85 501.40,498.60 499.15,494.85 498.40,489.60"/>
    </edge>
    <edge id=":C_8" function="internal">
        <lane id=":C_8_0" index="0" speed="6.51" length="9.03" shape="504.80,489.60 505.15,492.05 506.20,493.80 507.95,494.85 510.40,495.20"/>
    </edge>
    <edge id=":C_9" function="internal">
        <lane id=":C_9_0" index="0" speed="16.67" length="20.80" shape="504.80,489.60 504.80,510.40"/>
        <lane id=":C_9_1" index="1" speed="16.67" length="20.80" shape="501.60,489.60 501.60,510.40"/>
    </edge>
    <edge id=":C_11" function="internal">
        <lane id=":C_11_0" index="0" speed="9.26" length="5.01" shape="501.60,489.60 500.89,494.56"/>
    </edge>
    <edge id=":C_18" function="internal">
        <lane id=":C_18_0" index="0" speed="9.26" length="14.34" shape="500.89,494.56 500.85,494.85 498.60,498.60 494.85,500.85 489.60,501.60"/>
    </edge>
    <edge id=":C_12" function="internal">
        <lane id=":C_12_0" index="0" speed="6.51" length="9.03" shape="489.60,495.20 492.05,494.85 493.80,493.80 494.85,492.05 495.20,489.60"/>
    </edge>
    <edge id=":C_13" function="internal">
        <lane id=":C_13_0" index="0" speed="16.67" length="20.80" shape="489.60,495.20 510.40,495.20"/>
        <lane id=":C_13_1" index="1" speed="16.67" length="20.80" shape="489.60,498.40 510.40,498.40"/>
    </edge>
    <edge id=":C_15" function="internal">
        <lane id=":C_15_0" index="0" speed="9.26" length="5.01" shape="489.60,498.40 494.56,499.11"/>
    </edge>
    <edge id=":C_19" function="internal">
        <lane id=":C_19_0" index="0" speed="9.26" length="14.34" shape="494.56,499.11 494.85,499.15 498.60,501.40 500.85,505.15 501.60,510.40"/>
    </edge>
    <edge id=":T_0" function="internal">
        <lane id=":T_0_0" index="0" speed="16.67" length="14.40" shape="1107.20,504.80 1092.80,504.80"/>
        <lane id=":T_0_1" index="1" speed="16.67" length="14.40" shape="1107.20,501.60 1092.80,501.60"/>
    </edge>
    <edge id=":T_2" function="internal">
        <lane id=":T_2_0" index="0" speed="8.67" length="3.71" shape="1107.20,501.60 1103.56,500.89"/>
    </edge>
    <edge id=":T_8" function="internal">
        <lane id=":T_8_0" index="0" speed="8.67" length="13.14" shape="1103.56,500.89 1103.35,500.85 1100.60,498.60 1098.95,494.85 1098.40,489.60"/>
    </edge>
    <edge id=":T_3" function="internal">
        <lane id=":T_3_0" index="0" speed="6.51" length="9.03" shape="1101.60,489.60 1101.95,492.05 1103.00,493.80 1104.75,494.85 1107.20,495.20"/>
    </edge>
    <edge id=":T_4" function="internal">
        <lane id=":T_4_0" index="0" speed="8.67" length="16.85" shape="1101.60,489.60 1101.05,494.85 1099.40,498.60 1096.65,500.85 1092.80,501.60"/>
    </edge>
    <edge id=":T_5" function="internal">
        <lane id=":T_5_0" index="0" speed="6.51" length="9.03" shape="1092.80,495.20 1095.25,494.85 1097.00,493.80 1098.05,492.05 1098.40,489.60"/>
    </edge>
    <edge id=":T_6" function="internal">
        <lane id=":T_6_0" index="0" speed="16.67" length="14.40" shape="1092.80,495.20 1107.20,495.20"/>
        <lane id=":T_6_1" index="1" speed="16.67" length="14.40" shape="1092.80,498.40 1107.20,498.40"/>
    </edge>

    <edge id="c2n" from="C" to="N" priority="3">
        <lane id="c2n_0" index="0" speed="16.67" length="489.60" shape="504.80,510.40 504.80,1000.00"/>
        <lane id="c2n_1" index="1" speed="16.67" length="489.60" shape="501.60,510.40 501.60,1000.00"/>
    </edge>
    <edge id="c2s" from="C" to="S" priority="3">
        <lane id="c2s_0" index="0" speed="16.67" length="489.60" shape="495.20,489.60 495.20,0.00"/>
        <lane id="c2s_1" index="1" speed="16.67" length="489.60" shape="498.40,489.60 498.40,0.00"/>
    </edge>
    <edge id="c2t" from="C" to="T" priority="3">
        <lane id="c2t_0" index="0" speed="16.67" length="582.40" shape="510.40,495.20 1092.80,495.20"/>
        <lane id="c2t_1" index="1" speed="16.67" length="582.40" shape="510.40,498.40 1092.80,498.40"/>
    </edge>
    <edge id="c2w" from="C" to="W" priority="3">
        <lane id="c2w_0" index="0" speed="16.67" length="489.60" shape="489.60,504.80 0.00,504.80"/>
        <lane id="c2w_1" index="1" speed="16.67" length="489.60" shape="489.60,501.60 0.00,501.60"/>
    </edge>
    <edge id="e2t" from="E" to="T" priority="3">
        <lane id="e2t_0" index="0" speed="16.67" length="492.80" shape="1600.00,504.80 1107.20,504.80"/>
        <lane id="e2t_1" index="1" speed="16.67" length="492.80" shape="1600.00,501.60 1107.20,501.60"/>
    </edge>
    <edge id="n2c" from="N" to="C" priority="3">
        <lane id="n2c_0" index="0" speed="16.67" length="489.60" shape="495.20,1000.00 495.20,510.40"/>
        <lane id="n2c_1" index="1" speed="16.67" length="489.60" shape="498.40,1000.00 498.40,510.40"/>
    </edge>
    <edge id="s2c" from="S" to="C" priority="3">
        <lane id="s2c_0" index="0" speed="16.67" length="489.60" shape="504.80,0.00 504.80,489.60"/>
        <lane id="s2c_1" index="1" speed="16.67" length="489.60" shape="501.60,0.00 501.60,489.60"/>
    </edge>
    <edge id="t2c" from="T" to="C" priority="3">
        <lane id="t2c_0" index="0" speed="16.67" length="582.40" shape="1092.80,504.80 510.40,504.80"/>
        <lane id="t2c_1" index="1" speed="16.67" length="582.40" shape="1092.80,501.60 510.40,501.60"/>
    </edge>
    <edge id="t2e" from="T" to="E" priority="3">
        <lane id="t2e_0" index="0" speed="16.67" length="492.80" shape="1107.20,495.20 1600.00,495.20"/>
        <lane id="t2e_1" index="1" speed="16.67" length="492.80" shape="1107.20,498.40 1600.00,498.40"/>
    </edge>
    <edge id="t2ts" from="T" to="TS" priority="1">
        <lane id="t2ts_0" index="0" speed="13.89" length="439.60" shape="1098.40,489.60 1098.40,50.00"/>
    </edge>
    <edge id="ts2t" from="TS" to="T" priority="1">
        <lane id="ts2t_0" index="0" speed="13.89" length="439.60" shape="1101.60,50.00 1101.60,489.60"/>
    </edge>
    <edge id="w2c" from="W" to="C" priority="3">
        <lane id="w2c_0" index="0" speed="16.67" length="489.60" shape="0.00,495.20 489.60,495.20"/>
        <lane id="w2c_1" index="1" speed="16.67" length="489.60" shape="0.00,498.40 489.60,498.40"/>
    </edge>

    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="41" state="GGGgrrrrGGGgrrrr"/>
        <phase duration="4"  state="yyyyrrrryyyyrrrr"/>
        <phase duration="41" state="rrrrGGGgrrrrGGGg"/>
        <phase duration="4"  state="rrrryyyyrrrryyyy"/>
    </tlLogic>

    <junction id="C" type="traffic_light" x="500.00" y="500.00" incLanes="n2c_0 n2c_1 t2c_0 t2c_1 s2c_0 s2c_1 w2c_0 w2c_1" intLanes=":C_0_0 :C_1_0 :C_1_1 :C_16_0 :C_4_0 :C_5_0 :C_5_1 :C_17_0 :C_8_0 :C_9_0 :C_9_1 :C_18_0 :C_12_0 :C_13_0 :C_13_1 :C_19_0" shape="493.60,510.40 506.40,510.40 506.84,508.18 507.40,507.40 508.18,506.84 509.18,506.51 510.40,506.40 510.40,493.60 508.18,493.16 507.40,492.60 506.84,491.82 506.51,490.82 506.40,489.60 493.60,489.60 493.16,491.82 492.60,492.60 491.82,493.16 490.82,493.49 489.60,493.60 489.60,506.40 491.82,506.84 492.60,507.40 493.16,508.18 493.49,509.18">
        <request index="0"  response="0000000000000000" foes="0000000001100000" cont="0"/>
        <request index="1"  response="1000000000000000" foes="1111100011100000" cont="0"/>
        <request index="2"  response="1000000010000000" foes="1111100011100000" cont="0"/>
        <request index="3"  response="1000011010000000" foes="1110011011100000" cont="1"/>
        <request index="4"  response="0000011000000000" foes="0000011000000000" cont="0"/>
        <request index="5"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="6"  response="0000111000001111" foes="1000111000001111" cont="0"/>
        <request index="7"  response="0110111000001110" foes="0110111000001110" cont="1"/>
        <request index="8"  response="0000000000000000" foes="0110000000000000" cont="0"/>
        <request index="9"  response="0000000010000000" foes="1110000011111000" cont="0"/>
        <request index="10" response="1000000010000000" foes="1110000011111000" cont="0"/>
        <request index="11" response="1000000010000110" foes="1110000011100110" cont="1"/>
        <request index="12" response="0000000000000110" foes="0000000000000110" cont="0"/>
        <request index="13" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="14" response="0000111100001110" foes="0000111110001110" cont="0"/>
        <request index="15" response="0000111001101110" foes="0000111001101110" cont="1"/>
    </junction>
    <junction id="E" type="dead_end" x="1600.00" y="500.00" incLanes="t2e_0 t2e_1" intLanes="" shape="1600.00,500.00 1600.00,493.60 1600.00,500.00"/>
    <junction id="N" type="dead_end" x="500.00" y="1000.00" incLanes="c2n_0 c2n_1" intLanes="" shape="500.00,1000.00 506.40,1000.00 500.00,1000.00"/>
    <junction id="S" type="dead_end" x="500.00" y="0.00" incLanes="c2s_0 c2s_1" intLanes="" shape="500.00,0.00 493.60,0.00 500.00,0.00"/>
    <junction id="T" type="priority" x="1100.00" y="500.00" incLanes="e2t_0 e2t_1 ts2t_0 c2t_0 c2t_1" intLanes=":T_0_0 :T_0_1 :T_8_0 :T_3_0 :T_4_0 :T_5_0 :T_6_0 :T_6_1" shape="1107.20,506.40 1107.20,493.60 1104.98,493.16 1104.20,492.60 1103.64,491.82 1103.31,490.82 1103.20,489.60 1096.80,489.60 1096.36,491.82 1095.80,492.60 1095.02,493.16 1094.02,493.49 1092.80,493.60 1092.80,506.40">
        <request index="0" response="00000000" foes="00010000" cont="0"/>
        <request index="1" response="00000000" foes="00010000" cont="0"/>
        <request index="2" response="11100000" foes="11110000" cont="1"/>
        <request index="3" response="11000000" foes="11000000" cont="0"/>
        <request index="4" response="11000111" foes="11000111" cont="0"/>
        <request index="5" response="00000000" foes="00000100" cont="0"/>
        <request index="6" response="00000000" foes="00011100" cont="0"/>
        <request index="7" response="00000000" foes="00011100" cont="0"/>
    </junction>
    <junction id="TS" type="dead_end" x="1100.00" y="50.00" incLanes="t2ts_0" intLanes="" shape="1100.00,50.00 1096.80,50.00 1100.00,50.00"/>
    <junction id="W" type="dead_end" x="0.00" y="500.00" incLanes="c2w_0 c2w_1" intLanes="" shape="0.00,500.00 0.00,506.40 0.00,500.00"/>

    <junction id=":C_16_0" type="internal" x="499.11" y="505.44" incLanes=":C_3_0 s2c_0 s2c_1" intLanes=":C_5_0 :C_5_1 :C_7_0 :C_8_0 :C_9_0 :C_9_1 :C_13_0 :C_13_1 :C_15_0"/>
    <junction id=":C_17_0" type="internal" x="505.44" y="500.89" incLanes=":C_7_0 w2c_0 w2c_1" intLanes=":C_1_0 :C_1_1 :C_3_0 :C_9_0 :C_9_1 :C_11_0 :C_12_0 :C_13_0 :C_13_1"/>
    <junction id=":C_18_0" type="internal" x="500.89" y="494.56" incLanes=":C_11_0 n2c_0 n2c_1" intLanes=":C_0_0 :C_1_0 :C_1_1 :C_5_0 :C_5_1 :C_7_0 :C_13_0 :C_13_1 :C_15_0"/>
    <junction id=":C_19_0" type="internal" x="494.56" y="499.11" incLanes=":C_15_0 t2c_0 t2c_1" intLanes=":C_1_0 :C_1_1 :C_3_0 :C_4_0 :C_5_0 :C_5_1 :C_9_0 :C_9_1 :C_11_0"/>
    <junction id=":T_8_0" type="internal" x="1103.56" y="500.89" incLanes=":T_2_0 c2t_0 c2t_1" intLanes=":T_4_0 :T_5_0 :T_6_0 :T_6_1"/>

    <connection from="c2t" to="t2ts" fromLane="0" toLane="0" via=":T_5_0" dir="r" state="M"/>
    <connection from="c2t" to="t2e" fromLane="0" toLane="0" via=":T_6_0" dir="s" state="M"/>
    <connection from="c2t" to="t2e" fromLane="1" toLane="1" via=":T_6_1" dir="s" state="M"/>
    <connection from="e2t" to="t2c" fromLane="0" toLane="0" via=":T_0_0" dir="s" state="M"/>
    <connection from="e2t" to="t2c" fromLane="1" toLane="1" via=":T_0_1" dir="s" state="M"/>
    <connection from="e2t" to="t2ts" fromLane="1" toLane="0" via=":T_2_0" dir="l" state="m"/>
    <connection from="n2c" to="c2w" fromLane="0" toLane="0" via=":C_0_0" tl="C" linkIndex="0" dir="r" state="O"/>
    <connection from="n2c" to="c2s" fromLane="0" toLane="0" via=":C_1_0" tl="C" linkIndex="1" dir="s" state="O"/>
    <connection from="n2c" to="c2s" fromLane="1" toLane="1" via=":C_1_1" tl="C" linkIndex="2" dir="s" state="O"/>
    <connection from="n2c" to="c2t" fromLane="1" toLane="1" via=":C_3_0" tl="C" linkIndex="3" dir="l" state="o"/>
    <connection from="s2c" to="c2t" fromLane="0" toLane="0" via=":C_8_0" tl="C" linkIndex="8" dir="r" state="O"/>
    <connection from="s2c" to="c2n" fromLane="0" toLane="0" via=":C_9_0" tl="C" linkIndex="9" dir="s" state="O"/>
    <connection from="s2c" to="c2n" fromLane="1" toLane="1" via=":C_9_1" tl="C" linkIndex="10" dir="s" state="O"/>
    <connection from="s2c" to="c2w" fromLane="1" toLane="1" via=":C_11_0" tl="C" linkIndex="11" dir="l" state="o"/>
    <connection from="t2c" to="c2n" fromLane="0" toLane="0" via=":C_4_0" tl="C" linkIndex="4" dir="r" state="o"/>
    <connection from="t2c" to="c2w" fromLane="0" toLane="0" via=":C_5_0" tl="C" linkIndex="5" dir="s" state="o"/>
    <connection from="t2c" to="c2w" fromLane="1" toLane="1" via=":C_5_1" tl="C" linkIndex="6" dir="s" state="o"/>
    <connection from="t2c" to="c2s" fromLane="1" toLane="1" via=":C_7_0" tl="C" linkIndex="7" dir="l" state="o"/>
    <connection from="ts2t" to="t2e" fromLane="0" toLane="0" via=":T_3_0" dir="r" state="m"/>
    <connection from="ts2t" to="t2c" fromLane="0" toLane="1" via=":T_4_0" dir="l" state="m"/>
    <connection from="w2c" to="c2s" fromLane="0" toLane="0" via=":C_12_0" tl="C" linkIndex="12" dir="r" state="o"/>
    <connection from="w2c" to="c2t" fromLane="0" toLane="0" via=":C_13_0" tl="C" linkIndex="13" dir="s" state="o"/>
    <connection from="w2c" to="c2t" fromLane="1" toLane="1" via=":C_13_1" tl="C" linkIndex="14" dir="s" state="o"/>
    <connection from="w2c" to="c2n" fromLane="1" toLane="1" via=":C_15_0" tl="C" linkIndex="15" dir="l" state="o"/>

    <connection from=":C_0" to="c2w" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_1" to="c2s" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_1" to="c2s" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_3" to="c2t" fromLane="0" toLane="1" via=":C_16_0" dir="l" state="m"/>
    <connection from=":C_16" to="c2t" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_4" to="c2n" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_5" to="c2w" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_5" to="c2w" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_7" to="c2s" fromLane="0" toLane="1" via=":C_17_0" dir="l" state="m"/>
    <connection from=":C_17" to="c2s" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_8" to="c2t" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_9" to="c2n" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_9" to="c2n" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_11" to="c2w" fromLane="0" toLane="1" via=":C_18_0" dir="l" state="m"/>
    <connection from=":C_18" to="c2w" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":C_12" to="c2s" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":C_13" to="c2t" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_13" to="c2t" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":C_15" to="c2n" fromLane="0" toLane="1" via=":C_19_0" dir="l" state="m"/>
    <connection from=":C_19" to="c2n" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":T_0" to="t2c" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_0" to="t2c" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":T_2" to="t2ts" fromLane="0" toLane="0" via=":T_8_0" dir="l" state="m"/>
    <connection from=":T_8" to="t2ts" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":T_3" to="t2e" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":T_4" to="t2c" fromLane="0" toLane="1" dir="l" state="M"/>
    <connection from=":T_5" to="t2ts" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":T_6" to="t2e" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":T_6" to="t2e" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
