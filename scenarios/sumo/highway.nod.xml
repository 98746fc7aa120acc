<!-- A straight 3 km highway in two 1.5 km edges (SUMO plain XML; netconvert builds the .net.xml). -->
<nodes>
    <node id="A" x="0" y="0"/>
    <node id="B" x="1500" y="0"/>
    <node id="C" x="3000" y="0"/>
</nodes>
