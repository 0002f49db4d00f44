<edges>
    <edge id="highway" from="start" to="end" numLanes="5" width="4.0" speed="30.0" spreadType="center"/>
</edges>
