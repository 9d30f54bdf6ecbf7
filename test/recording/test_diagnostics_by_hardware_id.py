"""Two rigs in two namespaces recorded into one bag: each rig's diagnostics go to its own run.

The rigs publish on the one absolute ``/diagnostics`` (contract 1); the analysis must tell them
apart by ``hardware_id`` (the node's full name), never by topic. A bag recorded before that
change (each rig's diagnostics on ``<namespace>/diagnostics``) must still analyse the same.
Each rig skips its own, different number of stamps (the driver's truth), so a status given
to the wrong run shows as the wrong count.
"""
import json

import pytest
from helpers import inprocess_rig as ip

from flapping_ros.cli import main as cli

SKIPS = {'/a': set(range(300, 305)), '/b': {700, 701}}     # 5 and 2 stamps


def _two_rigs(path, legacy):
    writer = ip.open_bag(path, '/a', ip.legacy_diagnostics_topic('/a') if legacy
                         else ip.DIAGNOSTICS_TOPIC)
    ip.add_rig_topics(writer, '/b', ip.legacy_diagnostics_topic('/b') if legacy
                      else ip.DIAGNOSTICS_TOPIC)
    rigs = {ns: ip.InProcessRig(writer, ip.values(publish_rate_hz=50.0,
                                                  re_f=1e4 if ns == '/a' else 300.0),
                                node=f'{ns}/flapping_sim', namespace=ns,
                                diagnostics=(ip.legacy_diagnostics_topic(ns) if legacy
                                             else ip.DIAGNOSTICS_TOPIC))
            for ns in SKIPS}
    # Side by side in wall time: one stroke each in turn (publish ticks counted per rig).
    for stroke in range(30):
        for ns, rig in rigs.items():
            ticks = range(stroke * 50, (stroke + 1) * 50)
            rig.advance(1, skip={k - stroke * 50 for k in SKIPS[ns] if k in ticks})
    writer.close()
    return {ns: rig.missing for ns, rig in rigs.items()}


@pytest.mark.parametrize('legacy', [False, True], ids=['/diagnostics', '<ns>/diagnostics'])
def test_each_rigs_diagnostics_go_to_its_own_run(tmp_path, capsys, legacy):
    truth = _two_rigs(tmp_path / 'bag', legacy)
    assert truth == {'/a': 5, '/b': 2}
    code = cli.main(['analyze', str(tmp_path / 'bag'), '--json', '--no-figures', '-q'])
    out = capsys.readouterr()
    assert code == 0, out.err
    runs = {run['node']: run for run in json.loads(out.out)['runs']}
    assert set(runs) == {'/a/flapping_sim', '/b/flapping_sim'}
    for ns, missing in truth.items():
        run = runs[f'{ns}/flapping_sim']
        assert run['rig_missing_stamps'] == missing, (ns, run)
        assert run['analysis_missing_stamps'] == missing and run['missing_agree'] is True


def test_a_foreign_status_on_diagnostics_is_nobodys(tmp_path, capsys):
    """A status on /diagnostics whose hardware_id names no rig of the bag (another node's,
    with a rig-like name) is given to no run: the root rig's count stays its own."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message

    path = tmp_path / 'foreign'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values(publish_rate_hz=50.0))
    rig.advance(20, skip={100, 101, 102})
    foreign = DiagnosticArray(status=[DiagnosticStatus(
        name='/elsewhere/flapping_sim: rig', hardware_id='/elsewhere/flapping_sim',
        values=[KeyValue(key='missing_stamps', value='999')])])
    stamp = rig.rig.stamp_ns() + 1_000_000     # the latest status of the bag, 1 ms later
    foreign.header.stamp.sec, foreign.header.stamp.nanosec = divmod(stamp, 10**9)
    log = ip.EPOCH_NS + int(rig.wall_s * 1e9) + 5000
    writer.write('/diagnostics', serialize_message(foreign), log, log)
    writer.close()
    code = cli.main(['analyze', str(path), '--json', '--no-figures', '-q'])
    out = capsys.readouterr()
    assert code == 0, out.err
    (run,) = json.loads(out.out)['runs']
    assert run['rig_missing_stamps'] == 3 == rig.missing
