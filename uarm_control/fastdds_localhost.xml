<?xml version="1.0" encoding="UTF-8" ?>
<!-- uarm_control: Fast DDS transports on this host only (127.0.0.1 UDP and shared memory).
     Every entry point sets FASTRTPS_DEFAULT_PROFILES_FILE to this file unless UARM_NETWORK=open
     (uarm_control/network.py). -->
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
      </rtps>
    </participant>
  </profiles>
</dds>
