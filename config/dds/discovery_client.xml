<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of every process of a plant across hosts that discovers through the
  discovery server (discovery_server.xml): no multicast, one unicast server.

  Every plant process, on every host, starts with
      FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/discovery_client.xml
      ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET   (scripts/env sets LOCALHOST unless it is set)
  SUPER_CLIENT: each process learns every endpoint of the plant, not only those it matches,
  which the recorder (it subscribes to the topics it finds in the graph) and the nodes'
  wait for the recorder need. Only UDPv4 is used (no shared memory).

  The server address is host C of the test network of tests/hosts/; replace it with your
  server host's address (the same as in discovery_server.xml).
  See docs/interface.md, "Across hosts".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>pneumo_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="pneumo_twin_discovery_client" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>pneumo_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SUPER_CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.50.4e.45.55.4d.4f.54.57">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>10.213.13.3</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
