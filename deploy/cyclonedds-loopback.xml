<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS: loopback only, multicast off, unicast discovery on 127.0.0.1.
     capture-server and capturectl apply the same document by default
     (dds/live.cpp: default_config); pass it with dash-dash dds-config or CYCLONEDDS_URI=file://... -->
<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>
