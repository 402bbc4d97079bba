<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the DISCOVERY SERVER of a plant across hosts on a network without
  multicast. Exactly one process loads it: on the host whose address is below,
      FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/discovery_server.xml python3 -c \
          "import rclpy, time; rclpy.init(); n = rclpy.create_node('dds_server'); rclpy.spin(n)"
  (with a full Fast DDS install, `fastdds discovery -i 0 -l 10.213.13.3 -p 11811` is the same
  server). Every other process of the plant, on every host, loads discovery_client.xml.

  The address is host C of the test network of tests/hosts/ (10.213.13.3, inside network
  namespaces made by the test); replace it with your server host's address, in both files.
  The prefix (GUID prefix of the server) must be the same in both files.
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
    <participant profile_name="pneumo_twin_discovery_server" is_default_profile="true">
      <rtps>
        <prefix>44.53.00.5f.50.4e.45.55.4d.4f.54.57</prefix>
        <userTransports>
          <transport_id>pneumo_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>10.213.13.3</address><port>11811</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
