<!-- The highway has priority 3, the ramp 1 (the ramp yields). -->
<edges>
    <edge id="AB" from="A" to="B" numLanes="3" speed="30" width="3.5" priority="3"/>
    <edge id="ramp" from="R" to="B" numLanes="1" speed="22" width="3.5" priority="1"/>
    <edge id="BC" from="B" to="C" numLanes="4" speed="30" width="3.5" priority="3"/>
    <edge id="CD" from="C" to="D" numLanes="3" speed="30" width="3.5" priority="3"/>
</edges>
