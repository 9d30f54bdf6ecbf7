<?xml version="1.0" encoding="UTF-8" ?>
<!--
  flapping_ros: DDS on this machine only (Fast DDS 2.14, the version in ROS 2 Jazzy and in the
  PyPI wheels). Select it with
      export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/config/fastdds_localhost.xml
  together with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (the Makefile, the tests and .ci/run set
  both). Transports: shared memory, and UDPv4 restricted to the loopback interface; discovery
  unicast on 127.0.0.1, initial peers 127.0.0.1 (participant ids 0-31), no multicast.

  Note: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps (8.4) appends a shared-memory
  and an unrestricted UDPv4 transport of its own to these; the latter's two send-only sockets
  are then bound to 0.0.0.0 and to the external address (nothing is sent to a non-loopback
  destination). With ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT this profile alone is used and
  every socket is on 127.0.0.1. See docs/live-rig.md, "Network".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>flapping_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>flapping_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="flapping_localhost" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>flapping_shm</transport_id>
          <transport_id>flapping_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <!-- An explicit unicast list: no default multicast discovery locator. The user-data
               locators are left to Fast DDS (shared memory, and UDP on the allowed interface). -->
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
