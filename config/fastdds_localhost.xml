<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the Compass stack: a 10 MB shared-memory segment, so a 640x480 (or 1280x720) image
     crosses processes in one piece, and UDP on 127.0.0.1 only. Every command of the project points
     FASTRTPS_DEFAULT_PROFILES_FILE here (Makefile, test harness, compass-stack, demo). -->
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
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="compass_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>compass_shm</transport_id>
        <transport_id>compass_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
