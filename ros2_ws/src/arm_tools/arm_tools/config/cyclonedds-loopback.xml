<?xml version="1.0" encoding="UTF-8"?>
<!--
  Loopback-only Cyclone DDS configuration, applied by arm_tools unless CYCLONEDDS_URI is set.
  Unicast discovery to 127.0.0.1: every participant on the machine takes its own participant index,
  so MaxAutoParticipantIndex bounds how many processes can share one domain.
  To run across machines, write your own file with your NIC's address and one <Peer> per host,
  and point CYCLONEDDS_URI at it (see arm_tools/README.md).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
