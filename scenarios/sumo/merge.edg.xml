<edges>
    <edge id="AB" from="A" to="B" numLanes="2" speed="30" width="3.5"/>
    <edge id="ramp" from="R" to="B" numLanes="1" speed="22" width="3.5"/>
    <edge id="BC" from="B" to="C" numLanes="3" speed="30" width="3.5"/>
    <edge id="CD" from="C" to="D" numLanes="2" speed="30" width="3.5"/>
</edges>
