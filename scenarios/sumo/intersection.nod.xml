<!-- A 4-arm junction C: the major road W-E (2 lanes each way) has the right of way, the minor road
     N-S (1 lane each way) yields (a priority junction). -->
<nodes>
    <node id="W" x="-400" y="0" type="priority"/>
    <node id="E" x="400" y="0" type="priority"/>
    <node id="N" x="0" y="300" type="priority"/>
    <node id="S" x="0" y="-300" type="priority"/>
    <node id="C" x="0" y="0" type="priority"/>
</nodes>
