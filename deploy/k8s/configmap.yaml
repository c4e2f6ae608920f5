# Cyclone DDS inside the cluster: multicast off; readers in other pods list
# the server's headless Service as a peer.
apiVersion: v1
kind: ConfigMap
metadata:
  name: capture-dds
data:
  cyclonedds.xml: |
    <CycloneDDS><Domain id="any">
      <General><AllowMulticast>false</AllowMulticast></General>
      <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
        <Peers><Peer address="capture-server-dds.capture.svc.cluster.local"/></Peers></Discovery>
    </Domain></CycloneDDS>
