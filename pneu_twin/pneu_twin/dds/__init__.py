"""The twin's DDS transport on request: UDPv4 only, no Fast DDS shared memory (ROS-free).

``PNEU_DDS_TRANSPORT=udp`` runs the launcher's nodes (and, through ``scripts/env.sh``, a
shell's ROS processes) on UDPv4 alone; the default, ``shm``, leaves Fast DDS as it is
(shared memory and UDPv4).  Why one may want it: a participant SIGKILLed while the
others exchange data with it over shared memory leaves its segments, ports and their
interprocess locks behind; over UDP a dead reader is a closed socket.  Why it is not
the default: ``benchmarks/bench_kill_stall.py`` did not show it removing the stalls
seen after a kill (README, "DDS transport"), and a lock-step step costs the plant more
CPU over UDP.

How: rmw_fastrtps (Jazzy) puts its own transports (shared memory and UDPv4) on every
participant when ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, over any XML profile and
over ``FASTDDS_BUILTIN_TRANSPORTS``; it leaves them to Fast DDS's profile with
``SYSTEM_DEFAULT``.  So a LOCALHOST environment becomes SYSTEM_DEFAULT plus
:data:`UDP_LOCALHOST_PROFILE` (the rmw's LOCALHOST discovery, less shared memory); a
SUBNET or unset one gets ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``, which Fast DDS honours
there.  Participants with and without it talk to each other (over UDP).
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

# resolved: the source file under colcon's --symlink-install, the path scripts/env.sh names
UDP_LOCALHOST_PROFILE = Path(__file__).resolve().with_name('udp_localhost.xml')
RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PROFILE_ENVS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
BUILTIN_ENV = 'FASTDDS_BUILTIN_TRANSPORTS'
# ``PNEU_DDS_TRANSPORT``: ``shm`` (default) keeps Fast DDS's shared memory, ``udp`` removes it
CHOICE_ENV = 'PNEU_DDS_TRANSPORT'
CHOICES = ('udp', 'shm')
DEFAULT_CHOICE = 'shm'


def transport_env(env: Mapping[str, str]) -> dict[str, str]:
    """The variables to set over ``env`` so that a ROS process started with it uses
    UDPv4 only when ``PNEU_DDS_TRANSPORT=udp`` (empty: nothing to change).

    Left alone: ``PNEU_DDS_TRANSPORT`` unset or ``shm``, another rmw than Fast DDS, a
    profile file of the user's, a transport choice already made
    (``FASTDDS_BUILTIN_TRANSPORTS``), discovery OFF or SYSTEM_DEFAULT (the user's own
    profile decides).

    :param env: the process environment the ROS process will get.
    :raises ValueError: ``PNEU_DDS_TRANSPORT`` is neither ``udp`` nor ``shm``.
    """
    choice = env.get(CHOICE_ENV) or DEFAULT_CHOICE
    if choice not in CHOICES:
        raise ValueError(f'{CHOICE_ENV} = {choice!r} must be one of {", ".join(CHOICES)}')
    rmw = env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') or 'rmw_fastrtps_cpp'
    own = {'', str(UDP_LOCALHOST_PROFILE)}
    if choice == 'shm' or not rmw.startswith('rmw_fastrtps') or \
            any(env.get(key, '') not in own for key in PROFILE_ENVS):
        return {}
    scope = (env.get(RANGE_ENV) or 'SUBNET').upper()
    if scope == 'LOCALHOST':
        return {RANGE_ENV: 'SYSTEM_DEFAULT', PROFILE_ENVS[0]: str(UDP_LOCALHOST_PROFILE)}
    if scope == 'SUBNET' and not env.get(BUILTIN_ENV):
        return {BUILTIN_ENV: 'UDPv4'}
    return {}
