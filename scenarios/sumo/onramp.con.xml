<!-- SUMO lane 0 is the rightmost. The ramp feeds the acceleration lane BC_0, which has no continuation:
     ramp traffic must change left before C. -->
<connections>
    <connection from="AB" to="BC" fromLane="0" toLane="1"/>
    <connection from="AB" to="BC" fromLane="1" toLane="2"/>
    <connection from="AB" to="BC" fromLane="2" toLane="3"/>
    <connection from="ramp" to="BC" fromLane="0" toLane="0"/>
    <connection from="BC" to="CD" fromLane="1" toLane="0"/>
    <connection from="BC" to="CD" fromLane="2" toLane="1"/>
    <connection from="BC" to="CD" fromLane="3" toLane="2"/>
</connections>
