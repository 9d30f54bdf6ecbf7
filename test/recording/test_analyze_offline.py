"""``flapping-ros analyze`` on synthetic bags (no ROS graph) and on every kind of bad input.

The synthetic recording is integrated with scipy's solve_ivp at rtol 1e-10
(helpers/synthetic_bags.py), so
the St and tau' the analysis extracts from it are compared with the model's return map and
Floquet exponent, computed independently of that data.
"""
import json
import struct

import numpy as np
import pytest
from helpers import synthetic_bags
from helpers.tables import analyze_table

from flapping_ros.cli import main as cli
from flapping_ros.model.return_map import terminal_state
from flapping_ros.model.stability import tau_prime
from flapping_ros.recording.analysis import analyze_bag

SCHEDULE = [(10.0, 0.0, 20.0), (1e4, 20.0, 100.0), (300.0, 100.0, 150.0)]


@pytest.fixture(scope='module')
def synthetic_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('analyze') / 'synthetic'
    synthetic_bags.write_synthetic_bag(path, SCHEDULE)
    return path


@pytest.mark.slow
def test_every_segment_and_its_st_and_tau(synthetic_bag):
    analysis = analyze_bag(synthetic_bag)
    results = analysis.results
    assert [(r.re_f, r.t_start, r.t_end) for r in results] == SCHEDULE
    stationary, takeoff, slower = results
    # Re_f = 10 < Re_f* = 25: the speed decays; tau' from the fit agrees with the Floquet value.
    assert stationary.state == 'stationary' and stationary.settled
    assert stationary.model_state == 'stationary'
    assert stationary.tau_fit == pytest.approx(tau_prime(1.0, 1.0, 10.0), rel=0.01)
    assert stationary.tau_fit < 0
    # Re_f = 1e4: grows from ~1e-7 (linear), takes off and settles at the return map's St.
    assert takeoff.tau_fit == pytest.approx(tau_prime(1.0, 1.0, 1e4), rel=0.01)
    assert takeoff.tau_fit > 0 and takeoff.tau_fit_points >= 20
    assert takeoff.state == 'flight' and takeoff.settled
    reference = terminal_state(1.0, 1.0, 1e4).branch
    assert takeoff.strouhal == pytest.approx(reference.strouhal, rel=1e-3)
    assert takeoff.re_u == pytest.approx(reference.re_u, rel=1e-3)
    # Re_f = 300 entered in flight: no tau' (it says why), St of the new branch.
    assert slower.tau_fit is None and 'starts in flight' in slower.tau_note
    assert slower.settled
    assert slower.strouhal == pytest.approx(terminal_state(1.0, 1.0, 300.0).strouhal, rel=2e-3)
    assert abs(slower.strouhal_error) < 2e-3


def test_reset_starts_a_new_segment(tmp_path):
    # Same parameters republished at t' = 30 with the plate back at rest: the rig's ~/reset.
    synthetic_bags.write_synthetic_bag(tmp_path / 'reset',
                                      [(1e4, 0.0, 30.0), (1e4, 30.0, 44.0, 'reset')])
    first, second = analyze_bag(tmp_path / 'reset').results
    assert (first.cause, second.cause) == ('start', 'reset')
    assert second.t_start == 30.0
    assert second.initial_speed == pytest.approx(0.01, rel=1e-6)
    assert second.tau_fit == pytest.approx(tau_prime(1.0, 1.0, 1e4), rel=0.01)


@pytest.mark.slow
def test_gaps_in_the_samples(tmp_path):
    # A rig that cannot keep up publishes irregularly: gaps of up to 0.18 periods.
    rng = np.random.default_rng(1)

    def keep(t):
        mask = np.ones(len(t), dtype=bool)
        i = 0
        while i < len(t):
            if rng.random() < 0.3:
                mask[i:i + rng.integers(1, 9)] = False
            i += 9
        mask[[0, -1]] = True
        return mask

    _, t, _, _ = synthetic_bags.write_synthetic_bag(tmp_path / 'gaps', [
        (1e4, 0.0, 50.0), (300.0, 50.0, 80.0)], keep=keep)
    assert np.diff(t).max() > 0.15
    takeoff, slower = analyze_bag(tmp_path / 'gaps').results
    assert takeoff.tau_fit == pytest.approx(tau_prime(1.0, 1.0, 1e4), rel=0.01)
    assert takeoff.settled and slower.settled
    assert takeoff.strouhal == pytest.approx(terminal_state(1.0, 1.0, 1e4).strouhal, rel=2e-3)
    assert slower.strouhal == pytest.approx(terminal_state(1.0, 1.0, 300.0).strouhal, rel=2e-3)


def test_unsettled_segment_is_said_plainly(tmp_path):
    # 12 periods at Re_f = 1e4 from rest: still in the exponential growth at the end.
    synthetic_bags.write_synthetic_bag(tmp_path / 'short', [(1e4, 0.0, 12.0)])
    (result,) = analyze_bag(tmp_path / 'short').results
    assert not result.settled and result.state == 'not settled'
    assert 'not settled' in result.settle_note
    assert result.tau_fit == pytest.approx(tau_prime(1.0, 1.0, 1e4), rel=0.01)
    assert result.model_state == 'flight'


@pytest.mark.slow
def test_command_prints_table_json_csv_and_figures(synthetic_bag, tmp_path, capsys):
    figures = tmp_path / 'figures'
    table = tmp_path / 'table.csv'
    code = cli.main(['analyze', str(synthetic_bag), '--json', '--csv', str(table),
                     '--out-dir', str(figures), '--curve-points', '2', '-q'])
    out = capsys.readouterr()
    assert code == 0, out.err
    data = json.loads(out.out)
    assert [s['re_f'] for s in data['segments']] == [r for r, _, _ in SCHEDULE]
    assert data['segments'][0]['strouhal'] is None       # stationary: no St, said by 'state'
    assert data['segments'][0]['state'] == 'stationary'
    assert sorted(p.rsplit('/', 1)[1] for p in data['figures']) == [
        'early_growth.png', 'strouhal.png', 'velocity.png']
    for path in data['figures']:
        with open(path, 'rb') as stream:
            assert stream.read(8) == b'\x89PNG\r\n\x1a\n'
    rows = table.read_text().splitlines()
    assert len(rows) == 1 + len(SCHEDULE) and 'strouhal' in rows[0]
    code = cli.main(['analyze', str(synthetic_bag), '--no-figures', '-q'])
    out = capsys.readouterr()
    assert code == 0
    rows = analyze_table(out.out)
    assert [(float(r['Re_f']), float(r['t_from']), float(r['t_to'])) for r in rows] == SCHEDULE
    assert [(r['A'], r['M'], r['run'], r['seg']) for r in rows] == [
        ('1', '1', '1', '1'), ('1', '1', '1', '2'), ('1', '1', '1', '3')]
    assert [r['state'] for r in rows] == ['stationary', 'flight', 'flight']
    assert rows[0]['St'] == rows[0]['St_model'] == 'stationary' and rows[0]['Re_U'] == '0'
    assert float(rows[0]['tau_fit']) == pytest.approx(tau_prime(1.0, 1.0, 10.0), rel=0.01)
    assert float(rows[1]['tau_fit']) == pytest.approx(tau_prime(1.0, 1.0, 1e4), rel=0.01)
    assert rows[2]['tau_fit'] == '-'                    # entered in flight: said in a note
    for row, (re_f, _, _) in zip(rows[1:], SCHEDULE[1:]):   # 4 significant digits printed
        reference = terminal_state(1.0, 1.0, re_f).branch
        assert float(row['St']) == pytest.approx(reference.strouhal, rel=3e-3), row
        assert float(row['Re_U']) == pytest.approx(reference.re_u, rel=3e-3), row
    notes = out.out.split('\nnotes:\n', 1)[1].splitlines()
    assert any(n.startswith('  segment 3: ') and 'starts in flight' in n for n in notes), notes


def test_killed_recording_is_analysed_up_to_the_tear(tmp_path, capsys):
    writer, t, _, _ = synthetic_bags.write_synthetic_bag(
        tmp_path / 'killed', [(1e4, 0.0, 60.0)], close=False)
    # What a SIGKILL leaves: the flushed chunks, then half a chunk record.
    with open(writer.path, 'ab') as stream:
        stream.write(struct.pack('<BQ', 6, 10_000) + b'\x00' * 300)
    assert not (tmp_path / 'killed' / 'metadata.yaml').exists()
    analysis = analyze_bag(tmp_path / 'killed')
    assert not analysis.bag['complete']
    assert analysis.bag['topics']['/odom']['count'] == len(t)
    assert analysis.results[0].t_end == pytest.approx(t[-1])
    code = cli.main(['analyze', str(tmp_path / 'killed'), '--no-figures', '-q'])
    err = capsys.readouterr().err
    assert code == 0 and 'was not closed' in err


def _chunk_offsets(path):
    data = path.read_bytes()
    offset, found = 8, []
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        if opcode == 6:
            found.append((offset, length))
        offset += 9 + length
    return found


def _bad_inputs(tmp_path, synthetic_bag):
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from flapping_ros.bag.metadata import TopicInfo
    from flapping_ros.bag.writer import BagWriter
    from flapping_ros.ros.message_definitions import message_definition

    good = next(synthetic_bag.glob('*.mcap')).read_bytes()
    cases = {'missing': (tmp_path / 'nothing_here', 'no such file or directory')}
    empty_dir = tmp_path / 'empty_dir'
    empty_dir.mkdir()
    cases['empty directory'] = (empty_dir, 'no .mcap file')
    (tmp_path / 'empty.mcap').write_bytes(b'')
    cases['empty file'] = (tmp_path / 'empty.mcap', 'empty file')
    (tmp_path / 'text.mcap').write_text('this is not a bag\n')
    cases['not mcap'] = (tmp_path / 'text.mcap', 'not an MCAP file')
    (tmp_path / 'cut.mcap').write_bytes(good[:5])
    cases['truncated in magic'] = (tmp_path / 'cut.mcap', 'truncated')
    (tmp_path / 'cut2.mcap').write_bytes(good[:14])
    cases['truncated in header'] = (tmp_path / 'cut2.mcap', 'truncated')
    # A damaged chunk is skipped, not refused (test_bag_salvage); damage everywhere is refused.
    damaged = bytearray(good)
    for offset, length in _chunk_offsets(synthetic_bag / 'synthetic_0.mcap'):
        middle = offset + 9 + length // 2
        damaged[middle:middle + 64] = bytes(64)
    (tmp_path / 'corrupt.mcap').write_bytes(bytes(damaged))
    cases['every chunk corrupt'] = (tmp_path / 'corrupt.mcap', 'no message can be read')
    # A valid ROS 2 bag of something else.
    other = BagWriter(tmp_path / 'chatter')
    other.add_topic(TopicInfo('/chatter', 'std_msgs/msg/String', [synthetic_bags.RELIABLE], '',
                              *message_definition('std_msgs/msg/String')))
    for i in range(10):
        other.write('/chatter', serialize_message(String(data=f'hello {i}')), 10 + i, 10 + i)
    other.close()
    cases['unrelated bag'] = (tmp_path / 'chatter', 'no rig topics')
    # The rig's odom but not its parameters.
    partial = BagWriter(tmp_path / 'odom_only')
    partial.add_topic(TopicInfo('/odom', 'nav_msgs/msg/Odometry', [synthetic_bags.RELIABLE],
                                '', *message_definition('nav_msgs/msg/Odometry')))
    partial.close()
    cases['no rig/parameters'] = (tmp_path / 'odom_only', 'no rig/parameters topic')
    # An MCAP file that is not ROS 2 at all.
    with open(tmp_path / 'json.mcap', 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='', library='test')
        schema = writer.register_schema('Point', 'jsonschema', b'{}')
        channel = writer.register_channel('/points', 'json', schema)
        writer.add_message(channel, 1, b'{"x": 1}', 1)
        writer.finish()
    cases['not ros2'] = (tmp_path / 'json.mcap', 'not a ROS 2 bag')
    return cases


CASES = ['missing', 'empty directory', 'empty file', 'not mcap', 'truncated in magic',
         'truncated in header', 'every chunk corrupt', 'unrelated bag', 'no rig/parameters',
         'not ros2']


@pytest.fixture(scope='module')
def bad_inputs(tmp_path_factory, synthetic_bag):
    return _bad_inputs(tmp_path_factory.mktemp('bad'), synthetic_bag)


@pytest.mark.parametrize('case', CASES)
def test_bad_input_is_one_line_error(case, bad_inputs, capsys):
    from flapping_ros.cli import analyze as analyze_command

    path, words = bad_inputs[case]
    for run in (lambda: cli.main(['analyze', str(path), '-q']),
                lambda: analyze_command.main([str(path), '-q'])):
        code = run()
        out = capsys.readouterr()
        assert code == 2
        lines = out.err.strip().splitlines()
        assert len(lines) == 1, out.err
        assert 'error:' in lines[0] and words in lines[0], lines[0]
        assert 'Traceback' not in out.err


def test_unreadable_metadata_falls_back_to_the_mcap(synthetic_bag, tmp_path, capsys):
    import shutil
    copy = tmp_path / 'copy'
    shutil.copytree(synthetic_bag, copy)
    (copy / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    analysis = analyze_bag(copy)
    assert len(analysis.results) == len(SCHEDULE)
    assert any('metadata.yaml' in w for w in analysis.warnings)
