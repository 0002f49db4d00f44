<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T05:15:56.548784+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="highway-5-lanes.nod.xml"/>
        <edge-files value="highway-5-lanes.edg.xml"/>
    </input>

    <output>
        <output-file value="highway-5-lanes.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,10000.00,0.00" origBoundary="0.00,0.00,10000.00,0.00" projParameter="!"/>

    <edge id="highway" from="start" to="end" priority="-1" spreadType="center">
        <lane id="highway_0" index="0" speed="30.00" length="10000.00" width="4.00" shape="0.00,-8.00 10000.00,-8.00"/>
        <lane id="highway_1" index="1" speed="30.00" length="10000.00" width="4.00" shape="0.00,-4.00 10000.00,-4.00"/>
        <lane id="highway_2" index="2" speed="30.00" length="10000.00" width="4.00" shape="0.00,0.00 10000.00,0.00"/>
        <lane id="highway_3" index="3" speed="30.00" length="10000.00" width="4.00" shape="0.00,4.00 10000.00,4.00"/>
        <lane id="highway_4" index="4" speed="30.00" length="10000.00" width="4.00" shape="0.00,8.00 10000.00,8.00"/>
    </edge>

    <junction id="end" type="dead_end" x="10000.00" y="0.00" incLanes="highway_0 highway_1 highway_2 highway_3 highway_4" intLanes="" shape="10000.00,-10.00 10000.00,10.00"/>
    <junction id="start" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,10.00 0.00,-10.00"/>

</net>
