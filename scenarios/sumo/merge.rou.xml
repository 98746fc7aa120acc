<!-- Main-road and ramp traffic (IDM, LC2013); the ramp vehicles have to merge. -->
<routes>
    <vType id="car" carFollowModel="IDM" delta="4" accel="2.0" decel="4.5" emergencyDecel="9" tau="1.2"
           minGap="2.5" length="4.8" width="1.8" speedFactor="normc(0.9,0.12,0.6,1.2)"/>
    <vType id="ego" carFollowModel="IDM" delta="4" accel="2.0" decel="4.5" emergencyDecel="9" tau="1.2"
           minGap="2.5" length="4.8" width="1.8" speedFactor="1"/>
    <route id="main" edges="AB BC CD"/>
    <route id="onramp" edges="ramp BC CD"/>
    <flow id="main" type="car" route="main" begin="0" end="36000" probability="0.5"
          departLane="random" departSpeed="desired"/>
    <flow id="ramp" type="car" route="onramp" begin="0" end="36000" probability="0.25"
          departLane="0" departSpeed="desired"/>
</routes>
