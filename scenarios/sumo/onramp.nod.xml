<!-- A 3-lane highway A-B-C-D with a one-lane on-ramp R-B joining from the right at B: B-C is a 4-lane
     acceleration section, and the highway drops back to 3 lanes at C. -->
<nodes>
    <node id="A" x="0" y="0" type="priority"/>
    <node id="R" x="420" y="-70" type="priority"/>
    <node id="B" x="800" y="0" type="priority"/>
    <node id="C" x="1100" y="0" type="priority"/>
    <node id="D" x="2600" y="0" type="priority"/>
</nodes>
