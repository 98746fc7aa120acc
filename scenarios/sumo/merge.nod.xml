<!-- A 2-lane highway with an on-ramp joining from the right at B; the acceleration lane ends at C. -->
<nodes>
    <node id="A" x="0" y="0"/>
    <node id="R" x="450" y="-45"/>
    <node id="B" x="800" y="0"/>
    <node id="C" x="1050" y="0"/>
    <node id="D" x="2400" y="0"/>
</nodes>
