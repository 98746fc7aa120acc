<!-- Traffic on every crossing route through C: straight, left and right from each arm (IDM, LC2013). -->
<routes>
    <vType id="car" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="2.0" decel="4.5"
           emergencyDecel="9" tau="1.2" minGap="2.5" length="4.8" width="1.8"
           speedFactor="normc(0.95,0.1,0.7,1.2)"/>
    <vType id="truck" vClass="truck" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="1.0"
           decel="4.0" emergencyDecel="8" tau="1.5" minGap="3.0" length="10.0" width="2.5" maxSpeed="20"/>
    <vType id="ego" carFollowModel="IDM" laneChangeModel="LC2013" delta="4" accel="2.0" decel="4.5"
           emergencyDecel="9" tau="1.2" minGap="2.5" length="4.8" width="1.8" speedFactor="1"/>
    <route id="WE" edges="WC CE"/> <route id="WN" edges="WC CN"/> <route id="WS" edges="WC CS"/>
    <route id="EW" edges="EC CW"/> <route id="ES" edges="EC CS"/> <route id="EN" edges="EC CN"/>
    <route id="NS" edges="NC CS"/> <route id="NE" edges="NC CE"/> <route id="NW" edges="NC CW"/>
    <route id="SN" edges="SC CN"/> <route id="SW" edges="SC CW"/> <route id="SE" edges="SC CE"/>
    <flow id="WE" type="car" route="WE" begin="0" end="36000" probability="0.15" departLane="random" departSpeed="desired"/>
    <flow id="WN" type="car" route="WN" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="WS" type="car" route="WS" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="EW" type="car" route="EW" begin="0" end="36000" probability="0.15" departLane="random" departSpeed="desired"/>
    <flow id="EWt" type="truck" route="EW" begin="0" end="36000" probability="0.02" departLane="best" departSpeed="desired"/>
    <flow id="ES" type="car" route="ES" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="EN" type="car" route="EN" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="NS" type="car" route="NS" begin="0" end="36000" probability="0.06" departLane="best" departSpeed="desired"/>
    <flow id="NE" type="car" route="NE" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="NW" type="car" route="NW" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="SN" type="car" route="SN" begin="0" end="36000" probability="0.06" departLane="best" departSpeed="desired"/>
    <flow id="SNt" type="truck" route="SN" begin="0" end="36000" probability="0.01" departLane="best" departSpeed="desired"/>
    <flow id="SW" type="car" route="SW" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
    <flow id="SE" type="car" route="SE" begin="0" end="36000" probability="0.03" departLane="best" departSpeed="desired"/>
</routes>
