"""The twin's DDS transport choice (ROS-free): which variables make a process UDPv4-only
(``PNEU_DDS_TRANSPORT=udp``; the default leaves Fast DDS as it is).

That a process started with them really has no shared memory is tested where a graph
runs (``tests/graph/test_realtime.py``: the plant maps no /dev/shm/fastrtps_* file).
"""
from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from pneu_twin.dds import UDP_LOCALHOST_PROFILE, transport_env
from tests.helpers import REPO

FASTDDS = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp', 'PNEU_DDS_TRANSPORT': 'udp'}


def test_localhost_discovery_becomes_the_udp_localhost_profile():
    # rmw_fastrtps puts shared memory back for LOCALHOST over any profile: the same
    # discovery comes from the profile under SYSTEM_DEFAULT instead
    env = transport_env({**FASTDDS, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
                   'FASTRTPS_DEFAULT_PROFILES_FILE': str(UDP_LOCALHOST_PROFILE)}
    # applied twice, nothing more changes
    assert transport_env({**FASTDDS, **env}) == {}


@pytest.mark.parametrize('scope', [None, 'SUBNET'])
def test_subnet_discovery_gets_udp_builtin_transports(scope):
    env = {**FASTDDS, **({} if scope is None else {'ROS_AUTOMATIC_DISCOVERY_RANGE': scope})}
    assert transport_env(env) == {'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


def test_the_default_leaves_fast_dds_as_it_is():
    env = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert transport_env(env) == {}
    assert transport_env({**env, 'PNEU_DDS_TRANSPORT': ''}) == {}


@pytest.mark.parametrize('env', [
    {'PNEU_DDS_TRANSPORT': 'shm', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
    {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
    {'FASTRTPS_DEFAULT_PROFILES_FILE': '/the/users/own.xml',
     'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
    {'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'},
])
def test_the_users_choices_are_left_alone(env):
    assert transport_env({**FASTDDS, **env}) == {}


def test_a_bad_choice_is_refused_with_its_range():
    with pytest.raises(ValueError, match=r'PNEU_DDS_TRANSPORT = .udpp. must be one of udp, shm'):
        transport_env({'PNEU_DDS_TRANSPORT': 'udpp'})


def test_the_profile_is_udp_only_on_localhost():
    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(UDP_LOCALHOST_PROFILE).getroot()
    kinds = [t.text for t in root.iterfind('.//d:transport_descriptor/d:type', ns)]
    assert kinds == ['UDPv4']
    allowed = [a.text for a in root.iterfind('.//d:interfaceWhiteList/d:address', ns)]
    assert allowed == ['127.0.0.1']
    participant = root.find('.//d:participant', ns)
    assert participant.get('is_default_profile') == 'true'
    assert participant.find('.//d:useBuiltinTransports', ns).text == 'false'
    peers = [a.text for a in participant.iterfind('.//d:initialPeersList//d:address', ns)]
    assert peers == ['127.0.0.1']
    assert participant.find('.//d:metatrafficMulticastLocatorList', ns) is None


UDP = {'PNEU_DDS_TRANSPORT': 'udp'}


@pytest.mark.parametrize('given', [
    {}, {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}, UDP,
    {**UDP, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'},
    {**UDP, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'},
    {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'PNEU_DDS_TRANSPORT': 'shm'},
    {**UDP, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'FASTRTPS_DEFAULT_PROFILES_FILE': '/own.xml'},
])
def test_env_sh_applies_the_same_rule(given):
    """``scripts/env.sh`` (for a shell's own ROS processes) sets what the launcher's rule
    sets (its twin in bash)."""
    keys = ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'FASTRTPS_DEFAULT_PROFILES_FILE',
            'FASTDDS_BUILTIN_TRANSPORTS')
    base = {k: v for k, v in os.environ.items() if k not in keys + ('PNEU_DDS_TRANSPORT',
                                                                     'FASTDDS_DEFAULT_PROFILES_FILE')}
    base['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
    script = f'source {REPO / "scripts" / "env.sh"} --no-install && env -0'
    out = subprocess.run(['bash', '-c', script], env={**base, **given}, capture_output=True,
                         text=True, check=True).stdout
    after = dict(item.split('=', 1) for item in out.split('\0') if '=' in item)
    expected = {**given, **transport_env({**base, **given})}
    assert {k: after.get(k) for k in keys} == {k: expected.get(k) for k in keys}


def test_pneu_and_env_sh_refuse_a_bad_choice_in_one_line():
    """A bad ``PNEU_DDS_TRANSPORT`` is refused before anything runs, in one line naming
    the variable and its values, exit 2: by ``scripts/env.sh`` (which then sets
    nothing, and the ``pneu`` front door stops there) and by the command line itself
    (``python -m pneu_twin.cli``, without the front door)."""
    env = {**os.environ, 'PNEU_DDS_TRANSPORT': 'udpp'}
    said = "PNEU_DDS_TRANSPORT = 'udpp' must be one of udp, shm"
    for command, prefix in ((['pneu'], 'scripts/env.sh: '),
                            ([sys.executable, '-m', 'pneu_twin.cli'], 'pneu simulate: error: ')):
        out = subprocess.run([*command, 'simulate', '--duration', '0.1'], env=env,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and out.stdout == '', out
        (line,) = out.stderr.strip().splitlines()
        assert line.startswith(prefix + said), line
    script = f'unset VIRTUAL_ENV; source {REPO / "scripts" / "env.sh"}; echo "$? ${{VIRTUAL_ENV:-unset}}"'
    shell = subprocess.run(['bash', '-c', script], env=env, capture_output=True, text=True,
                           timeout=60)
    assert shell.stdout.split() == ['2', 'unset'], shell
