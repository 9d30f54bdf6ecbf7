"""Two real rigs in two namespaces, both on the absolute /diagnostics, recorded into one bag.

Contract 1: each status names its rig by ``hardware_id`` (the node's full name) and
``name = '<full name>: rig'``. Checked with an independent reader (``rosbags``) on the bag;
then the recorder's report and ``flapping-ros analyze`` must give each rig its own count
(a status associated by topic namespace would go to no rig: /diagnostics is at the root), and
neither rig takes the other's status for a twin's (both run on).
"""
import json
import signal
import subprocess

import pytest
from helpers.processes import venv_bin, with_process_tails
from helpers.sim_driver import DRIVER_ERRORS, Driver

pytestmark = [pytest.mark.ros, pytest.mark.live, pytest.mark.slow]

RIGS = ('/a', '/b')


def _sim(launch, namespace, *extra):
    return launch([venv_bin('sim'), '--ros-args', '-r', f'__ns:={namespace}',
                   '-p', 'publish_rate_hz:=100.0', '-p', 'diagnostics_rate_hz:=10.0',
                   '-p', 'real_time_factor:=5.0', '-p', 'dt:=0.002', *extra])


def test_two_rigs_diagnostics_on_one_topic_each_go_to_its_own_run(launch, ros_domain, tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / 'two'
    topics = [f'{ns}/{suffix}' for ns in RIGS for suffix in ('odom', 'rig/parameters')]
    recorder = launch([venv_bin('record'), '-o', bag, *topics, '/diagnostics'])
    recorder.wait_for('recording to', 30)
    sims = {'/a': _sim(launch, '/a'), '/b': _sim(launch, '/b', '-p', 'publish_clock:=false',
                                                 '-p', 're_f:=300.0')}
    drivers = [Driver(ros_domain, rig_node=f'{ns}/flapping_sim', name=f'follow_{ns[1:]}')
               for ns in RIGS]
    try:
        for topic in topics + ['/diagnostics']:
            recorder.wait_for(f'subscribed to {topic} ', 60)
        for driver in drivers:
            driver.wait_sim_time(20.0, 90.0)
        assert all(process.proc.poll() is None for process in sims.values())
    except DRIVER_ERRORS as error:
        raise with_process_tails(error, [recorder, *sims.values()]) from None
    finally:
        for driver in drivers:
            driver.close()
    recorder.signal(signal.SIGINT)
    assert recorder.wait(60) == 0, recorder.output
    for process in sims.values():
        process.signal(signal.SIGINT)
        assert process.wait(30) == 0, process.output

    # The bag, read by rosbags: one /diagnostics topic, statuses of both rigs by hardware_id.
    store = get_typestore(Stores.ROS2_JAZZY)
    seen = {}
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == '/diagnostics']
        for connection, _, raw in reader.messages(connections=connections):
            for status in store.deserialize_cdr(raw, connection.msgtype).status:
                seen.setdefault(status.hardware_id, set()).add(status.name)
    assert seen == {f'{ns}/flapping_sim': {f'{ns}/flapping_sim: rig'} for ns in RIGS}

    lines = sorted(line.strip() for line in recorder.output.splitlines()
                   if 'missing stamps (counted by the rig)' in line)
    assert lines == [f'{ns}/flapping_sim: rig: missing stamps (counted by the rig): 0'
                     for ns in RIGS], recorder.output
    result = subprocess.run([venv_bin('flapping-ros'), 'analyze', str(bag), '--json',
                             '--no-figures', '-q'], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    runs = {run['node']: run for run in json.loads(result.stdout)['runs']}
    assert set(runs) == {f'{ns}/flapping_sim' for ns in RIGS}
    for run in runs.values():
        # (analyze's own grid count is None here: at real_time_factor 5 the stamps are 5
        # publish periods apart, which run_report.grid_count takes for an older rig.)
        assert run['rig_missing_stamps'] == 0 and run['rig_missing_in_window'] == 0, run
