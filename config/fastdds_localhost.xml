<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the Compass stack: nothing leaves 127.0.0.1.
     - Shared memory (10 MB segment) carries data between processes of this machine: a 640x480 or
       1280x720 image crosses in one piece. A sample larger than the segment (a 4000x3000 rgb8 frame is
       36 MB) is not delivered over SHM; perception_node says so at start-up and counts it when it shows.
     - UDPv4 only on 127.0.0.1 (interfaceWhiteList), for discovery and what SHM cannot carry.
     - Discovery is unicast to 127.0.0.1 (initial peers, up to 32 participants a domain), no multicast, so
       no socket is bound on 0.0.0.0, a multicast group or an external interface. Only the discovery
       (metatraffic) locators are set: user data keeps the default locators of both transports, so it
       goes over shared memory (setting a UDP default locator would send every image over UDP).
     rmw_fastrtps must not run it with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: that mode appends a UDP
     transport of its own without the whitelist, which binds send sockets on 0.0.0.0 and on every
     interface. Every Compass process that starts rclpy (nodes, compass-stack, compass-bag, the demo) goes
     through compass_common.ros.dds.init_rclpy: when LOCALHOST is asked for and no profile of the user's
     own is set, it points FASTRTPS_DEFAULT_PROFILES_FILE here and hands rmw the range SYSTEM_DEFAULT,
     under which this profile alone decides what is bound (README, "What the stack binds"). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>compass_shm</transport_id>
      <type>SHM</type>
      <segment_size>10485760</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>compass_udp_loopback</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="compass_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>compass_shm</transport_id>
        <transport_id>compass_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
