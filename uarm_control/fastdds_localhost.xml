<?xml version="1.0" encoding="UTF-8" ?>
<!-- uarm_control: Fast DDS transports on this host only (127.0.0.1 UDP and shared memory), and a
     2-s participant lease: a killed peer leaves the ROS graph within 2 s (Fast DDS's default is 20 s),
     which is how a controller tells a dead plant from a slow one (uarm_control/laws/supervision.py).
     The lease is asserted every 0.5 s by Fast DDS's own threads, whatever the Python code is doing.
     Every entry point sets FASTRTPS_DEFAULT_PROFILES_FILE to this file unless UARM_NETWORK=open
     (then fastdds_open.xml: the default transports, the same lease) (uarm_control/network.py). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>uarm_udp_localhost</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>uarm_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="uarm_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>uarm_udp_localhost</transport_id>
          <transport_id>uarm_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
