<!-- Main-road and ramp traffic, cars and trucks (IDM, LC2013); ramp vehicles have to merge. -->
<routes>
    <vType id="car" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="2.0" decel="4.5"
           emergencyDecel="9" tau="1.2" minGap="2.5" length="4.8" width="1.8"
           speedFactor="normc(0.9,0.12,0.6,1.2)"/>
    <vType id="truck" vClass="truck" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="1.0"
           decel="4.0" emergencyDecel="8" tau="1.5" minGap="3.0" length="12.0" width="2.5" maxSpeed="25"
           speedFactor="normc(0.95,0.05,0.8,1.05)"/>
    <vType id="ego" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="2.0" decel="4.5"
           emergencyDecel="9" tau="1.2" minGap="2.5" length="4.8" width="1.8" speedFactor="1"/>
    <route id="main" edges="AB BC CD"/>
    <route id="onramp" edges="ramp BC CD"/>
    <flow id="main_car" type="car" route="main" begin="0" end="36000" probability="0.45"
          departLane="random" departSpeed="desired"/>
    <flow id="main_truck" type="truck" route="main" begin="0" end="36000" probability="0.08"
          departLane="random" departSpeed="desired"/>
    <flow id="ramp_car" type="car" route="onramp" begin="0" end="36000" probability="0.12"
          departLane="0" departSpeed="desired"/>
    <flow id="ramp_truck" type="truck" route="onramp" begin="0" end="36000" probability="0.02"
          departLane="0" departSpeed="desired"/>
</routes>
