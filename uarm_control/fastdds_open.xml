<?xml version="1.0" encoding="UTF-8" ?>
<!-- uarm_control with UARM_NETWORK=open: Fast DDS's default transports (every interface), with the
     2-s participant lease of fastdds_localhost.xml, so a dead peer on another machine is seen within
     2 s as well (uarm_control/network.py, uarm_control/laws/supervision.py). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="uarm_open" is_default_profile="true">
      <rtps>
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
