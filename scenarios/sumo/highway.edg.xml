<!-- Four 3.5 m lanes, 30 m/s (108 km/h) limit. -->
<edges>
    <edge id="AB" from="A" to="B" numLanes="4" speed="30" width="3.5"/>
    <edge id="BC" from="B" to="C" numLanes="4" speed="30" width="3.5"/>
</edges>
