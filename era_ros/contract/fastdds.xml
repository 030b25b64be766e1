<?xml version="1.0" encoding="UTF-8" ?>
<!-- FastDDS profile for the ERA graph. The built-in shared-memory transport uses 0.5 MB segments, smaller
     than one 500x500 rgb observation (750 kB), so such samples fell back to fragmented UDP (docs/results.md has the latencies).
     A 16 MB segment keeps whole observations in shared memory between processes on one host; UDP stays
     for discovery and for peers on other hosts.
     Intra-process delivery is off. With it on, a writer hands its sample straight to a reader of the same
     process, outside the reliable protocol: if that reader's history is full (a keep-all reader holds at most
     5,000 unread samples, and the fault suite's storm of stale actions fills it), the sample is refused and
     never sent again, and every later sample of that writer waits behind it. That is how the expert, which
     runs in its driver's process, lost its answer to the storm. Off, the same writer goes through shared
     memory like any other, and a refused sample is repaired by the reliable protocol. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <library_settings>
    <intraprocess_delivery>OFF</intraprocess_delivery>
  </library_settings>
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
