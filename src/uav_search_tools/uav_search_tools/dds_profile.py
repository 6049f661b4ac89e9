"""Fast DDS XML profiles for one participant per host: UDPv4 only, static unicast peers (ROS-free).

The participant of a host listens for discovery (SPDP/SEDP metatraffic) on its own
address only, at the RTPS well-known port of participant 0 of the domain, and
announces itself to the same port of every other host (the initial peers list):
no multicast, no shared memory (``useBuiltinTransports`` false: only the UDPv4
transport of the profile, which only uses that address). Fast DDS ports
(RTPS 2.2, 9.6.1.1): PB + DG*domain + offset + PG*participant, with PB 7400, DG 250,
PG 2 and offsets d1 = 10 (discovery unicast), d3 = 11 (user data unicast),
d0 = 0 (discovery multicast, unused here), d2 = 1 (user multicast, unused).
"""
from xml.sax.saxutils import escape

PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN = 7400, 250, 2
DISCOVERY_UNICAST, USER_UNICAST = 10, 11
SOCKET_BUFFER = 1 << 20     # bytes: a step's estimates of every UAV arrive at once (IP fragments of ~40 kB each)
PROFILES_ENV = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")   # Fast DDS 2.x, 3.x


def port(domain, offset, participant=0):
    """The RTPS well-known UDP port of ``participant`` in ``domain`` for ``offset`` (d0..d3)."""
    return PORT_BASE + DOMAIN_GAIN * domain + offset + PARTICIPANT_GAIN * participant


def _locator(address, udp_port=None):
    p = f"<port>{udp_port}</port>" if udp_port is not None else ""
    return f"<locator><udpv4><address>{escape(address)}</address>{p}</udpv4></locator>"


def fastdds_profile(address, peers, domain):
    """The XML profile of the participant at ``address`` (IPv4) that discovers ``peers``
    (the other hosts' IPv4 addresses) in ROS_DOMAIN_ID ``domain``."""
    discovery = port(domain, DISCOVERY_UNICAST)
    initial = "".join(_locator(a, discovery) for a in peers)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_only</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>{escape(address)}</address></interfaceWhiteList>
        <sendBufferSize>{SOCKET_BUFFER}</sendBufferSize>
        <receiveBufferSize>{SOCKET_BUFFER}</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="uav_search_udp_static_peers" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>udp_only</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <defaultUnicastLocatorList>{_locator(address, port(domain, USER_UNICAST))}</defaultUnicastLocatorList>
        <builtin>
          <metatrafficUnicastLocatorList>{_locator(address, discovery)}</metatrafficUnicastLocatorList>
          <initialPeersList>{initial}</initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def profile_env(path):
    """The environment a ROS 2 process needs to take its participant from the profile
    at ``path``: rmw_fastrtps_cpp, and SYSTEM_DEFAULT discovery range, so that the rmw
    leaves the profile's transports and peers as they are (Jazzy)."""
    env = {name: path for name in PROFILES_ENV}
    env.update(RMW_IMPLEMENTATION="rmw_fastrtps_cpp", ROS_AUTOMATIC_DISCOVERY_RANGE="SYSTEM_DEFAULT",
               ROS_STATIC_PEERS="")
    return env
