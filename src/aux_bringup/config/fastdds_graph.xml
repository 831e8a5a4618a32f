<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant profile of run_graph's processes (FASTRTPS_DEFAULT_PROFILES_FILE; a profile the
  user names there or in FASTDDS_DEFAULT_PROFILES_FILE is used instead). Participants announce
  themselves every 0.25 s instead of every 3 s: a participant created after another often matched it
  only at the other's next announcement, 1-2 s of a graph start-up (doc/architecture.md, "the graph's
  fixed costs"). Nothing else changes.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="aux_graph" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
