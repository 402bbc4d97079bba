<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a plant across hosts on a network WITHOUT multicast: static peers.

  Every process of the plant, on every host, starts with
      FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/static_peers.xml
      ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET   (scripts/env sets LOCALHOST unless it is set)
  Discovery is unicast to the addresses in initialPeersList (list every host of the plant,
  this one included); nothing is sent to a multicast group. Only UDPv4 is used (no shared
  memory), so two processes of one host also talk over the network stack.

  The addresses below are the test network of tests/hosts/ (10.213.13.1-3, made inside network
  namespaces by the test); replace them with your hosts' addresses. A host runs at most
  maxInitialPeersRange DDS participants (one per ROS process: the plant, its recorder, an HMI).
  See docs/interface.md, "Across hosts".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>pneumo_udpv4</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>8</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="pneumo_twin_static_peers" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>pneumo_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- a unicast metatraffic locator on every interface, default port: no multicast -->
          <metatrafficUnicastLocatorList>
            <locator/>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>10.213.13.1</address></udpv4></locator>
            <locator><udpv4><address>10.213.13.2</address></udpv4></locator>
            <locator><udpv4><address>10.213.13.3</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
