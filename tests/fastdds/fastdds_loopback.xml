<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS 2.9 on loopback only (docs/ros2.md "Second DDS vendor"):
     one UDPv4 transport whitelisted to 127.0.0.1, no builtin transports (no
     shared memory, no default interfaces), unicast discovery sent to the
     initial peer 127.0.0.1 (Fast DDS tries participant ids 0..3 there, i.e.
     ports 7400 + 250 domain + 10 + 2 id, where Cyclone's participants with
     ParticipantIndex auto listen), and every locator of ours on 127.0.0.1
     (no multicast locator: port 0 = the well-known port of our id). -->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="capture_loopback" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>loopback_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
