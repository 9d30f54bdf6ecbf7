"""DDS stays on this machine: the UDP sockets of a running sim and recorder, seen by the kernel.

Real processes (``sim`` at 1 kHz and ``record``) on a unique ROS domain with the project's Fast
DDS profile (config/fastdds_localhost.xml, set by conftest for every process). While both run
and messages flow, their UDP sockets are read from /proc (fd links -> socket inodes -> the
kernel's /proc/PID/net/udp and udp6 tables).

* With ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` the profile alone configures Fast DDS:
  every socket is bound to 127.0.0.1.
* With ``LOCALHOST`` (what the Makefile, the tests and CI use, so that DDS stays local even if
  the profile cannot be read) rmw_fastrtps appends a UDPv4 transport of its own without an
  interface allowlist. Every socket DDS *receives* on (the participant's discovery and user
  ports, and the unique-flow ports from 7000, all bound to an explicit port) is on 127.0.0.1;
  the one exception is that transport's send-only sockets, bound to port 0 (an ephemeral
  port): one on 0.0.0.0 and one per non-loopback IPv4 address of the machine. They are never
  read from, and every destination DDS sends to is on loopback or shared memory.
"""
import ipaddress
import signal
import time

import pytest
from helpers.proc_sockets import ephemeral_port_range, local_ipv4_addresses, udp_sockets
from helpers.processes import venv_bin

pytestmark = [pytest.mark.ros, pytest.mark.live]

LOOPBACK = ipaddress.ip_address('127.0.0.1')
ANY = ipaddress.ip_address('0.0.0.0')


def _run_rig(launch, ros_env, tmp_path, discovery_range):
    """Start record + sim, wait until odom flows, return (sockets by name, odom in the bag)."""
    env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range)
    recorder = launch([venv_bin('record'), '-o', tmp_path / 'bag', 'odom'], env=env)
    recorder.wait_for('recording to', timeout=60)
    sim = launch([venv_bin('sim'), '--ros-args', '-p', 'publish_rate_hz:=1000.0'], env=env)
    recorder.wait_for(r'subscribed to /odom', timeout=60)
    sim.wait_for(r'rig ready', timeout=60)
    _wait_for_bag_data(tmp_path / 'bag', recorder)
    sockets = {'sim': udp_sockets(sim.pid), 'record': udp_sockets(recorder.pid)}
    recorder.signal(signal.SIGINT)
    assert recorder.wait(30) == 0, recorder.output
    sim.signal(signal.SIGINT)
    sim.wait(30)

    from mcap.reader import make_reader
    with open(next((tmp_path / 'bag').glob('*.mcap')), 'rb') as stream:
        odom = sum(1 for _ in make_reader(stream).iter_messages(topics=['/odom']))
    return sockets, odom


def _wait_for_bag_data(bag, recorder, size=20_000, timeout=60.0):
    """Block until the recorder has flushed ``size`` bytes (messages are flowing)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        files = list(bag.glob('*.mcap'))
        if files and files[0].stat().st_size >= size:
            return
        assert recorder.proc.poll() is None, recorder.output
        time.sleep(0.1)
    pytest.fail(f'no data reached {bag} within {timeout} s:\n{recorder.output}')


def _describe(sockets):
    return ', '.join(f'{s.family} {s.address}:{s.port}' for s in sockets)


@pytest.mark.slow
def test_system_default_with_profile_binds_only_loopback(launch, ros_env, tmp_path):
    sockets, odom = _run_rig(launch, ros_env, tmp_path, 'SYSTEM_DEFAULT')
    assert odom > 100, f'DDS did not carry odom from sim to recorder ({odom} messages)'
    for name, found in sockets.items():
        assert found, f'{name} has no UDP socket at all (is Fast DDS running?)'
        assert all(s.family == 'udp' and s.address == LOOPBACK for s in found), \
            f'{name}: {_describe(found)}'


@pytest.mark.slow
def test_localhost_with_profile_receives_only_on_loopback(launch, ros_env, tmp_path):
    sockets, odom = _run_rig(launch, ros_env, tmp_path, 'LOCALHOST')
    assert odom > 100, f'DDS did not carry odom from sim to recorder ({odom} messages)'
    low, high = ephemeral_port_range()
    external = local_ipv4_addresses()
    for name, found in sockets.items():
        assert not [s for s in found if s.family == 'udp6'], f'{name}: {_describe(found)}'
        bound = [s for s in found if not low <= s.port <= high]    # explicit ports: receivers
        ephemeral = [s for s in found if low <= s.port <= high]    # bind(port 0): senders
        assert bound, f'{name} listens on no UDP port: {_describe(found)}'
        assert all(s.address == LOOPBACK for s in bound), \
            f'{name} receives on a non-loopback address: {_describe(bound)}'
        # The named exception: rmw_fastrtps's own UDPv4 transport (LOCALHOST mode) opens one
        # send socket on 0.0.0.0 and one per external address; nothing else is off loopback.
        off_loopback = [s for s in ephemeral if s.address != LOOPBACK]
        assert {s.address for s in off_loopback} <= {ANY} | external, _describe(off_loopback)
        assert len(off_loopback) == len({s.address for s in off_loopback}), \
            f'{name}: more than one send socket per address: {_describe(off_loopback)}'
        if not off_loopback:
            pytest.fail(f'{name}: no socket off loopback any more: the LOCALHOST exception is '
                        f'gone, update docs/live-rig.md "Network" and this test '
                        f'({_describe(found)})')
