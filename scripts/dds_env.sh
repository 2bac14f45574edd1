# Sourced by the scripts: keep DDS on this machine unless the user configured it. Also for a
# second shell on a running suite: `export ROS_DOMAIN_ID=<the run's id>; source scripts/dds_env.sh`
# (the exact line is printed by run_scenario.sh and run_node.sh at start).
# - CYCLONEDDS_URI: loopback-only unicast (127.0.0.1, no multicast) unless already set.
# - ROS_DOMAIN_ID: a random id in ROS 2's safe range 1..101 unless already set (other DDS
#   participants may be live on domain 0 of a shared machine).
# Set RNN_DDS_USE_NETWORK=1 to leave both to ROS 2's defaults (e.g. nodes on several hosts).
if [ "${RNN_DDS_USE_NETWORK:-0}" != "1" ]; then
    if [ -z "${CYCLONEDDS_URI:-}" ]; then
        export CYCLONEDDS_URI='<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer Address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'
    fi
    export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
    if [ -z "${ROS_DOMAIN_ID:-}" ]; then
        export ROS_DOMAIN_ID=$(( (RANDOM % 101) + 1 ))
    fi
fi
