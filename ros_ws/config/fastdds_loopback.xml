<?xml version="1.0" encoding="UTF-8" ?>
<!-- Keeps every DDS socket of the hmr graph on this host: UDPv4 bound to the loopback interface
     only. No shared-memory transport: Fast DDS 3.2 segfaulted at participant creation after our
     fault-injection tests had SIGKILLed nodes (stale /dev/shm port segments; cf. eProsima/Fast-DDS#6501);
     UDP on lo cost ~10 % of lockstep speed here when measured (docs/architecture.md, "DDS stays on this host"). fastdds_loopback_shm.xml has SHM. Loaded through FASTDDS_DEFAULT_PROFILES_FILE by `hmr run` and the tests,
     with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT so the rmw adds no transports of its own.
     To run the simulator and the control stack on two hosts, point FASTDDS_DEFAULT_PROFILES_FILE at
     a profile with a real interface instead (see docs/architecture.md, "DDS stays on this host"). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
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
          <transport_id>hmr_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <!-- The lease of a participant that falls silent (default 20 s). `hmr run` writes its own
               copy of this profile to BAG/params/fastdds.xml with the lease set to
               lockstep.timeout_s + 5 s, so that a node paused for less than the timeout is not
               dropped (hmr_runtime.dds); the stepper learns that a node on this host has died from
               its process, at once. 5 s here is for the tools that use this file as it is. -->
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
