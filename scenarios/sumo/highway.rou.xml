<!-- Dense traffic, about one vehicle a second (about 100 on the road at once): IDM cars and trucks
     with spread desired speeds, SUMO's LC2013 lane changing. The ego's type drives at the limit. -->
<routes>
    <vTypeDistribution id="traffic">
        <vType id="car" probability="0.85" carFollowModel="IDM" delta="4" accel="2.0" decel="4.5"
               emergencyDecel="9" tau="1.2" minGap="2.5" length="4.8" width="1.8"
               speedFactor="normc(0.9,0.12,0.6,1.2)"/>
        <vType id="truck" probability="0.15" vClass="truck" carFollowModel="IDM" delta="4" accel="1.0"
               decel="4.0" emergencyDecel="8" tau="1.5" minGap="3.0" length="12" width="2.5" maxSpeed="25"
               speedFactor="normc(0.85,0.05,0.7,1.0)"/>
    </vTypeDistribution>
    <vType id="ego" carFollowModel="IDM" delta="4" accel="2.0" decel="4.5" emergencyDecel="9" tau="1.2"
           minGap="2.5" length="4.8" width="1.8" speedFactor="1"/>
    <route id="main" edges="AB BC"/>
    <flow id="left" type="traffic" route="main" begin="0" end="36000" probability="0.45"
          departLane="random" departSpeed="desired"/>
    <flow id="right" type="traffic" route="main" begin="0" end="36000" probability="0.45"
          departLane="random" departSpeed="desired"/>
</routes>
