<nodes>
    <node id="start" x="0.0" y="0.0"/>
    <node id="end" x="10000.0" y="0.0"/>
</nodes>
