<!-- The major road has priority 3, the minor road 1: netconvert gives the minor road's links "yield". -->
<edges>
    <edge id="WC" from="W" to="C" numLanes="2" speed="16.67" width="3.5" priority="3"/>
    <edge id="CE" from="C" to="E" numLanes="2" speed="16.67" width="3.5" priority="3"/>
    <edge id="EC" from="E" to="C" numLanes="2" speed="16.67" width="3.5" priority="3"/>
    <edge id="CW" from="C" to="W" numLanes="2" speed="16.67" width="3.5" priority="3"/>
    <edge id="NC" from="N" to="C" numLanes="1" speed="13.89" width="3.5" priority="1"/>
    <edge id="CS" from="C" to="S" numLanes="1" speed="13.89" width="3.5" priority="1"/>
    <edge id="SC" from="S" to="C" numLanes="1" speed="13.89" width="3.5" priority="1"/>
    <edge id="CN" from="C" to="N" numLanes="1" speed="13.89" width="3.5" priority="1"/>
</edges>
