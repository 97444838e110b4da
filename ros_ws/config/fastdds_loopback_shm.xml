<?xml version="1.0" encoding="UTF-8" ?>
<!-- OPTIONAL, not the default: the loopback profile plus Fast DDS's shared-memory transport
     (select it with HMR_FASTDDS_PROFILE=ros_ws/config/fastdds_loopback_shm.xml). ~10 % faster
     lockstep here, but Fast DDS 3.2 can segfault at start-up when it reopens a shared-memory port
     segment left behind by a killed process (seen in our own kill tests; cf. eProsima/Fast-DDS#6501).
     Keeps every DDS socket of the hmr graph on this host: shared memory, plus UDPv4 bound to the
     loopback interface only. Loaded through FASTDDS_DEFAULT_PROFILES_FILE by `hmr run` and the tests,
     with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so the rmw adds no transports of its own.
     To run the simulator and the control stack on two hosts, point FASTDDS_DEFAULT_PROFILES_FILE at
     a profile with a real interface instead (see docs/architecture.md, "DDS stays on this host"). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hmr_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hmr_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaces>
          <allowlist>
            <interface name="lo"/>
          </allowlist>
        </interfaces>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="hmr_loopback_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>hmr_shm</transport_id>
          <transport_id>hmr_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>5</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
