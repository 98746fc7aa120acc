<!-- SUMO lane 0 is the rightmost. The acceleration lane BC_0 has no continuation: ramp traffic
     must change left before C. -->
<connections>
    <connection from="AB" to="BC" fromLane="0" toLane="1"/>
    <connection from="AB" to="BC" fromLane="1" toLane="2"/>
    <connection from="ramp" to="BC" fromLane="0" toLane="0"/>
    <connection from="BC" to="CD" fromLane="1" toLane="0"/>
    <connection from="BC" to="CD" fromLane="2" toLane="1"/>
</connections>
