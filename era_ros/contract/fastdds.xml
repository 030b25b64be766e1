<?xml version="1.0" encoding="UTF-8" ?>
<!-- FastDDS profile for the ERA graph. The built-in shared-memory transport uses 0.5 MB segments, smaller
     than one 500x500 rgb observation (750 kB), so such samples fell back to fragmented UDP (docs/results.md has the latencies).
     A 16 MB segment keeps whole observations in shared memory between processes on one host; UDP stays
     for discovery and for peers on other hosts. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>era_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
      <maxMessageSize>4194304</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>era_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="era_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>era_shm</transport_id>
        <transport_id>era_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
