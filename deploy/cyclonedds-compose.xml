<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS between the compose services: unicast discovery by service
     name, multicast off. Only for a container network; tests and benchmarks
     here use cyclonedds-loopback.xml. -->
<CycloneDDS><Domain id="any">
  <General><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
    <Peers><Peer address="server"/><Peer address="watcher"/></Peers></Discovery>
</Domain></CycloneDDS>
