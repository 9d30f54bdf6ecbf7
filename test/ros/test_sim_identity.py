"""One rig per name, one rig per topic set: a second sim with the same fully qualified name, or
with its odom topic already taken, refuses to start (one line, exit 2); the first runs on.

Two real ``flapping-ros sim`` processes on one ROS domain; the test process watches the first
one's odom stream with a lean subscriber (test_sim_stalls.StampProbe).
"""
import pytest
from test_sim_stalls import SIM, StampProbe

pytestmark = [pytest.mark.ros, pytest.mark.live]


def start(launch, *args):
    return launch([SIM, 'sim', '--ros-args', '-p', 'publish_rate_hz:=100.0', *args])


def refused_line(process):
    """The one error line of a refused start (or, when discovery was slower than
    DISCOVERY_WAIT, of the newcomer that stopped as soon as it saw the older twin)."""
    assert process.wait(30) == 2, process.output
    lines = [line for line in process.output.splitlines() if line.strip()]
    assert lines[-1].startswith('flapping-ros sim: error: '), lines
    assert len(lines) == 1 or 'rig ready' in lines[0], lines
    assert 'Traceback' not in process.output
    return lines[-1]


@pytest.mark.slow
def test_a_second_rig_of_the_same_name_or_on_the_same_odom_topic_refuses_to_start(
        launch, ros_domain):
    probe = StampProbe(ros_domain)
    try:
        first = start(launch)
        probe.wait_until(lambda: len(probe.stamps) > 20, 30, 'odom from the first rig')
        # Same name, same namespace.
        line = refused_line(start(launch))
        assert 'a node named /flapping_sim is already running' in line
        # Another name, but the first rig's odom topic (and a namespace would not help:
        # the remap puts it back on /odom).
        line = refused_line(start(launch, '-r', '__node:=flapping_sim2', '-r', 'odom:=/odom',
                                  '-p', 'publish_clock:=false'))
        # (', started N s before this one' when discovery was slower than DISCOVERY_WAIT)
        assert '/odom already has a publisher (node /flapping_sim' in line
        assert 'a node named' not in line
        # The first rig ran on all the while; a rig in its own namespace starts.
        count = len(probe.stamps)
        probe.wait_until(lambda: len(probe.stamps) > count + 20, 10, 'odom after the refusals')
        assert first.proc.poll() is None
        second = start(launch, '-r', '__ns:=/rig2', '-p', 'publish_clock:=false')
        second.wait_for('rig ready', timeout=30)
        assert 'error' not in second.output
    finally:
        probe.close()
