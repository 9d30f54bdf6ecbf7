"""Issue 12's cases for ``flapping-ros analyze``: runs, publishers, sampling, labels, holes.

Recordings are built in this process (inprocess_rig: the ROS-free LiveRig driven the way the
sim node drives it, real ROS messages, BagWriter). Every number is checked against what the rig
really did (the driver's own record: parameters in force, v_x' at stroke starts, stamps skipped)
through independent computations: the Floquet tau' (stability.tau_prime) and the return map's
terminal state from the rig's own v_x' at a stroke start (return_map.terminal_state), never
against the analysis's output.
"""
import csv
import dataclasses
import heapq
import json

import pytest
from helpers import inprocess_rig as ip
from helpers.tables import analyze_table

from flapping_ros.bag.reader import BagReader
from flapping_ros.cli import main as cli
from flapping_ros.model.return_map import terminal_state
from flapping_ros.model.stability import tau_prime
from flapping_ros.recording.sampling import minimum_samples_per_stroke
from flapping_ros.util.errors import FlappingInputError


def _st(mass, amplitude, re_f, v0=0.01):
    return terminal_state(mass, amplitude, re_f, v0=v0).strouhal


def _analyze_json(path, capsys, *extra):
    code = cli.main(['analyze', str(path), '--json', '--no-figures', '-q', *extra])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out), out.err


# --- 12.1: a restarted rig is two runs ---------------------------------------------------------
@pytest.fixture(scope='module')
def restarted(tmp_path_factory):
    path = tmp_path_factory.mktemp('restart') / 'bag'
    writer = ip.open_bag(path)
    first = ip.InProcessRig(writer, ip.values())
    first.advance(60)
    first.stop()
    # SIGTERM, then `sim --ros-args -p re_f:=300 -p amplitude:=0.5` 0.3 s later.
    second = ip.InProcessRig(writer, ip.values(re_f=300.0, amplitude=0.5),
                             wall_s=first.wall_s + 0.3, run=2)
    second.advance(90)
    writer.close()
    return path


def test_restart_is_two_runs_each_right(restarted, capsys):
    data, _ = _analyze_json(restarted, capsys)
    assert [(r['run'], r['node'], r['cause']) for r in data['runs']] == [
        (1, '/flapping_sim', 'first'), (2, '/flapping_sim', 'restart')]
    assert data['runs'][1]['first_wall_ns'] > data['runs'][0]['first_wall_ns']
    one, two = data['segments']
    assert (one['run'], one['re_f'], one['amplitude']) == (1, 1e4, 1.0)
    assert (two['run'], two['re_f'], two['amplitude']) == (2, 300.0, 0.5)
    # The truth (issue 12.1): St 0.1908, tau' +2.51 for run 1; St 0.2047 for run 2.
    assert one['strouhal'] == pytest.approx(_st(1, 1, 1e4), rel=0.01)
    assert one['tau_fit'] == pytest.approx(tau_prime(1, 1, 1e4), rel=0.02)
    assert two['strouhal'] == pytest.approx(_st(1, 0.5, 300.0), rel=0.01)
    assert two['tau_fit'] == pytest.approx(tau_prime(1, 0.5, 300.0), rel=0.02)
    code = cli.main(['analyze', str(restarted), '--no-figures', '-q'])
    out = capsys.readouterr().out
    assert code == 0
    run_two = next(line for line in out.splitlines() if line.startswith('/ run 2: '))
    assert run_two.startswith('/ run 2: node /flapping_sim, first sample at ') and \
        run_two.endswith(', the rig restarted (its clock went back)'), run_two
    _assert_restart_rows(analyze_table(out))


def _assert_restart_rows(rows):
    """The printed rows of the ``restarted`` bag against the return map (4 digits printed)."""
    assert [(r['run'], float(r['Re_f']), float(r['A']), float(r['M']), r['state'])
            for r in rows] == [('1', 1e4, 1.0, 1.0, 'flight'), ('2', 300.0, 0.5, 1.0, 'flight')]
    assert float(rows[0]['St']) == pytest.approx(_st(1, 1, 1e4), rel=0.011), rows[0]
    assert float(rows[1]['St']) == pytest.approx(_st(1, 0.5, 300.0), rel=0.011), rows[1]
    assert float(rows[0]['tau_fit']) == pytest.approx(tau_prime(1, 1, 1e4), rel=0.021), rows[0]


# --- 12.1: two publishers on one rig's topics ----------------------------------------------------
def _interleaved(path, gids=False):
    """Two rigs on one namespace (the second `-r __node:=flapping_sim2`), messages interleaved."""
    paths = [path.parent / (path.name + '_a'), path.parent / (path.name + '_b')]
    for where, node, v in ((paths[0], '/flapping_sim', ip.values()),
                           (paths[1], '/flapping_sim2', ip.values(re_f=300.0, amplitude=0.5))):
        writer = ip.open_bag(where)
        rig = ip.InProcessRig(writer, v, wall_s=0.37 if node.endswith('2') else 0.0, node=node)
        rig.advance(60)
        writer.close()
    return paths


class MergedBag:
    """Two bags read as one recording (by log time), each source's messages with its own GIDs.

    Stands for the recorder's one-channel-per-publisher bags (contract 2): RawMessage gains
    ``publisher_gid``; publishers of one process share the first 12 GID bytes.
    """

    def __init__(self, paths, gids):
        self.readers = [BagReader(p) for p in paths]
        self.gids = gids
        self.mcap_path = self.readers[0].mcap_path
        self.topics = self.readers[0].topics
        self.warnings = []
        self.message_count = sum(r.message_count for r in self.readers)

    def messages(self, topics=None, in_log_time_order=True):
        def stream(reader, gid):
            for i, message in enumerate(reader.messages(topics)):
                yield message.log_time, i, message, gid

        streams = [stream(reader, gid) for reader, gid in zip(self.readers, self.gids)]
        for _, _, message, gid in heapq.merge(*streams):
            topic_gid = None if gid is None else gid + f'{hash(message.topic) & 0xffffffff:08x}'
            yield _WithGid(message, topic_gid)

    def summary(self):
        return {'path': str(self.mcap_path), 'complete': True, 'messages': self.message_count,
                'topics': {}}


@dataclasses.dataclass
class _WithGid:
    raw: object
    publisher_gid: str | None

    def __getattr__(self, name):
        return getattr(self.raw, name)


def test_two_publishers_interleaved_are_refused_naming_topic_and_nodes(tmp_path, capsys):
    paths = _interleaved(tmp_path / 'two')
    bag = MergedBag(paths, [None, None])
    from flapping_ros.recording.traces import read_run_traces
    with pytest.raises(FlappingInputError) as error:
        read_run_traces(bag)
    text = str(error.value)
    assert '/odom' in text and '/flapping_sim' in text and '/flapping_sim2' in text
    assert '\n' not in text
    # Without GIDs --node cannot separate the odom stream: it says so, it does not guess.
    with pytest.raises(FlappingInputError, match='no publisher GIDs'):
        read_run_traces(bag, node='/flapping_sim2')


@pytest.mark.parametrize('node, re_f, amplitude', [('/flapping_sim', 1e4, 1.0),
                                                   ('/flapping_sim2', 300.0, 0.5)])
def test_node_picks_one_of_two_publishers_by_gid(tmp_path, node, re_f, amplitude):
    from flapping_ros.recording.segment_results import analyze_segment
    from flapping_ros.recording.segments import split_segments
    from flapping_ros.recording.traces import read_run_traces
    paths = _interleaved(tmp_path / 'two')
    bag = MergedBag(paths, ['0f' * 12, 'a1' * 12])
    with pytest.raises(FlappingInputError, match='two publishers interleave.*--node'):
        read_run_traces(bag)
    (trace,) = read_run_traces(bag, node=node)
    assert trace.node == node
    (segment,) = split_segments(trace)
    result = analyze_segment(trace, segment).result
    assert (result.re_f, result.amplitude) == (re_f, amplitude)
    assert result.tau_fit == pytest.approx(tau_prime(1, amplitude, re_f), rel=0.02)
    if result.strouhal is not None:
        assert result.strouhal == pytest.approx(_st(1, amplitude, re_f), rel=0.01)


def test_same_named_rigs_are_refused(tmp_path):
    from flapping_ros.recording.traces import read_run_traces
    a, b = _interleaved(tmp_path / 'same')
    # Re-record the second rig under the first one's name.
    writer = ip.open_bag(tmp_path / 'same_c')
    rig = ip.InProcessRig(writer, ip.values(re_f=300.0), wall_s=0.37, node='/flapping_sim')
    rig.advance(30)
    writer.close()
    bag = MergedBag([a, tmp_path / 'same_c'], ['0f' * 12, 'a1' * 12])
    with pytest.raises(FlappingInputError, match='cannot\\s+tell them apart|two publishers'):
        read_run_traces(bag, node='/flapping_sim')
    with pytest.raises(FlappingInputError, match='more than one publisher interleave'):
        read_run_traces(MergedBag([a, tmp_path / 'same_c'], [None, None]))


# --- 12.2: sampling ------------------------------------------------------------------------------
def test_minimum_samples_per_stroke_follows_the_error_bound():
    # (4 pi)^3 beta n^-4 / 96 = tolerance at the minimum (module docstring), Nyquist floor 5.
    assert minimum_samples_per_stroke(0.036, 2e-3) == 5
    assert minimum_samples_per_stroke(0.338, 2e-3) == 8
    assert minimum_samples_per_stroke(1e-6, 2e-3) == 5
    n = minimum_samples_per_stroke(3.0, 1e-3)
    bound = (4 * 3.141592653589793) ** 3 * 3.0 / 96
    assert bound * n ** -4 <= 1e-3 < bound * (n - 1) ** -4


@pytest.fixture(scope='module')
def sampled(tmp_path_factory):
    """M = A = 1, Re_f = 1e4 at 4 Hz, published at 4, 5, 6, 8 and 20 samples per stroke."""
    out = {}
    for n in (4, 5, 6, 8, 20):
        path = tmp_path_factory.mktemp(f'n{n}') / 'bag'
        writer = ip.open_bag(path)
        rig = ip.InProcessRig(writer, ip.values(dt=1 / 600, frequency=4.0,
                                                publish_rate_hz=4.0 * n))
        rig.advance(70)
        writer.close()
        out[n] = path
    return out


@pytest.mark.slow
@pytest.mark.parametrize('n', [4, 5, 6, 8, 20])
def test_samples_per_stroke(sampled, n, capsys, tmp_path):
    table = tmp_path / 'rows.csv'
    data, _ = _analyze_json(sampled[n], capsys, '--csv', str(table))
    (row,) = data['segments']
    (written,) = csv.DictReader(table.open())
    if n < 5:
        assert row['strouhal'] is None and row['state'] == 'undersampled'
        assert row['settle_note'] == 'undersampled: 4 samples per stroke, need 5'
        assert row['tau_fit'] is None and 'undersampled' in row['tau_note']
        assert written['strouhal'] == '' and written['last_strouhal'] == ''
        code = cli.main(['analyze', str(sampled[n]), '--no-figures', '-q'])
        assert code == 0 and 'undersampled: 4 samples per stroke, need 5' in \
            capsys.readouterr().out
    else:
        assert row['settled'] and row['state'] == 'flight', row['settle_note']
        assert row['strouhal'] == pytest.approx(_st(1, 1, 1e4), rel=0.01)
        assert float(written['strouhal']) == pytest.approx(row['strouhal'])
        assert row['tau_fit'] == pytest.approx(tau_prime(1, 1, 1e4), rel=0.02)
        assert row['unmeasured_half_strokes'] == 0       # no gap tripped at the boundary
        assert row['half_strokes'] >= 2 * 69


def test_light_plate_needs_more_samples(tmp_path, capsys):
    # M = 0.1: the surge oscillation is ten times stronger (beta 0.34): 8 samples are needed.
    results = {}
    for n in (6, 8):
        path = tmp_path / f'light{n}'
        writer = ip.open_bag(path)
        rig = ip.InProcessRig(writer, ip.values(mass=0.1, dt=1 / 480, frequency=4.0,
                                                publish_rate_hz=4.0 * n))
        rig.advance(25)
        writer.close()
        (results[n],) = _analyze_json(path, capsys)[0]['segments']
    assert results[6]['strouhal'] is None
    assert results[6]['settle_note'] == 'undersampled: 6 samples per stroke, need 8'
    assert results[8]['strouhal'] == pytest.approx(_st(0.1, 1, 1e4), rel=0.01)


# --- 12.3 / 12.7: labels ------------------------------------------------------------------------
def test_not_settled_row_has_no_strouhal(tmp_path, capsys):
    path = tmp_path / 'short'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values())
    rig.advance(22)          # taking off, far from settled
    writer.close()
    table = tmp_path / 'rows.csv'
    (row,) = _analyze_json(path, capsys, '--csv', str(table))[0]['segments']
    assert row['state'] == 'not settled' and row['strouhal'] is None and row['re_u'] is None
    assert row['last_strouhal'] is not None and row['change_per_stroke'] > 0.01
    (written,) = csv.DictReader(table.open())
    assert written['strouhal'] == '' and written['last_strouhal'] != ''


def test_reset_speed_is_the_speed_set(tmp_path, capsys):
    # Published every 30 steps of 200 per stroke: the reset stroke start is off the grid.
    for speed in (0.01, 0.5):
        path = tmp_path / f'reset{speed}'
        writer = ip.open_bag(path)
        rig = ip.InProcessRig(writer, ip.values(publish_rate_hz=20.0 / 3.0))
        rig.advance(30)
        rig.set(initial_speed=speed)
        rig.reset()
        rig.advance(45)
        writer.close()
        rows = _analyze_json(path, capsys)[0]['segments']
        assert [r['cause'] for r in rows] == ['start', 'reset']
        assert rows[1]['initial_speed'] == speed
        assert rows[0]['initial_speed'] == 0.01


def test_late_recorder_starts_at_its_first_sample(tmp_path, capsys):
    path = tmp_path / 'late'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values())
    rig.writer = _Muted()
    rig.advance(5)
    rig.set(re_f=300.0)          # took effect at t = 5 s, before the recorder joined
    rig.advance(55.6)
    rig.writer = writer
    rig._publish_parameters(int(5e9))   # the latched event, delivered when the recorder joins
    rig.advance(50)
    writer.close()
    data, _ = _analyze_json(path, capsys)
    (row,) = data['segments']
    first = data['runs'][0]['time_from_s']
    assert 60.6 <= first <= 60.7
    assert row['t_start'] == pytest.approx(first) and not row['start_recorded']
    assert row['cause'] == 'start' or row['cause'] == 'parameters'
    assert row['strouhal'] == pytest.approx(_st(1, 1, 300.0, v0=1.0), rel=0.01)
    code = cli.main(['analyze', str(path), '--no-figures', '-q'])
    assert code == 0 and 'the recording starts after' in capsys.readouterr().out


class _Muted:
    def write(self, *args, **kwargs):
        pass


def test_one_call_is_one_combination(tmp_path, capsys):
    path = tmp_path / 'call'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values())
    rig.advance(10)
    rig.set_one_by_one(re_f=300.0, mass=2.0)   # two events at one stamp (older rigs)
    rig.advance(20)
    writer.close()
    rows = _analyze_json(path, capsys)[0]['segments']
    assert [(r['re_f'], r['mass']) for r in rows] == [(1e4, 1.0), (300.0, 2.0)]
    assert all(r['t_end'] > r['t_start'] for r in rows)


# --- issue 11: missing stamps --------------------------------------------------------------------
def _holes(path, lose=(), keys=True):
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values(publish_rate_hz=50.0), diagnostics_keys=keys)
    rig.advance(40, skip=set(range(700, 705)) | set(range(1201, 1203)), lose=lose)
    writer.close()
    return rig.missing


def test_missing_stamps_both_counts_agree(tmp_path, capsys):
    skipped = _holes(tmp_path / 'holes')
    data, err = _analyze_json(tmp_path / 'holes', capsys)
    (run,) = data['runs']
    assert skipped == 7
    assert run['analysis_missing_stamps'] == 7 and run['rig_missing_stamps'] == 7
    assert run['missing_agree'] is True and 'WARNING' not in err
    (row,) = data['segments']
    assert row['strouhal'] == pytest.approx(_st(1, 1, 1e4), rel=0.01)
    assert cli.main(['analyze', str(tmp_path / 'holes'), '--no-figures', '-q']) == 0
    out = capsys.readouterr().out
    assert 'missing stamps (counted by the rig): 7' in out
    assert 'missing stamps (counted by analyze on the publish grid): 7 in 2 gap(s)' in out


def test_missing_stamps_disagreement_is_loud(tmp_path, capsys):
    _holes(tmp_path / 'lost', lose={300, 301, 302})
    data, err = _analyze_json(tmp_path / 'lost', capsys)
    (run,) = data['runs']
    assert run['analysis_missing_stamps'] == 10 and run['rig_missing_stamps'] == 7
    assert run['missing_agree'] is False
    assert 'WARNING' in err and 'the rig counted 7 missing stamps, analyze 10' in err


def test_old_bag_without_rig_count_says_nothing_of_it(tmp_path, capsys):
    _holes(tmp_path / 'old', keys=False)
    data, err = _analyze_json(tmp_path / 'old', capsys)
    (run,) = data['runs']
    assert run['rig_missing_stamps'] is None and run['missing_agree'] is None
    assert run['analysis_missing_stamps'] == 7
    cli.main(['analyze', str(tmp_path / 'old'), '--no-figures', '-q'])
    assert 'counted by the rig' not in capsys.readouterr().out


def test_a_hole_at_a_boundary_is_left_out_not_bridged(tmp_path, capsys):
    # 8 samples per stroke (needs 5): a hole of 3 stamps spans 0.5 periods across a boundary.
    path = tmp_path / 'gap'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values(publish_rate_hz=8.0))
    rig.advance(70, skip={400, 401, 402})
    writer.close()
    (row,) = _analyze_json(path, capsys)[0]['segments']
    assert row['unmeasured_half_strokes'] >= 1
    assert row['strouhal'] == pytest.approx(_st(1, 1, 1e4), rel=0.01)


def test_unknown_node_is_one_line_exit_2(restarted, capsys):
    code = cli.main(['analyze', str(restarted), '--node', '/nobody', '--no-figures', '-q'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert '--node /nobody' in err[0] and '/flapping_sim' in err[0]


# --- issue 11.5: a figure is written completely or not at all ------------------------------------
def test_figure_write_error_leaves_nothing(restarted, tmp_path, capsys, monkeypatch):
    import errno

    import matplotlib.figure
    real = matplotlib.figure.Figure.savefig

    def full_disk(self, target, **options):
        real(self, target, **options)      # the bytes go out, then the disk is full
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(matplotlib.figure.Figure, 'savefig', full_disk)
    out_dir = tmp_path / 'figures'
    code = cli.main(['analyze', str(restarted), '--out-dir', str(out_dir), '--curve-points', '0',
                     '-q'])
    out = capsys.readouterr()
    assert code == 1
    _assert_restart_rows(analyze_table(out.out))             # the results were printed
    (line,) = out.err.strip().splitlines()
    assert 'velocity.png' in line and 'No space left on device' in line
    assert list(out_dir.iterdir()) == []                     # no 0-byte figure, no temporary


def test_paper_figures_are_saved_atomically(tmp_path, monkeypatch):
    import errno

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from flapping_ros.paper import figures as paper_figures
    figure = plt.figure()
    target = tmp_path / 'fig.png'
    target.write_bytes(b'old complete figure')
    monkeypatch.setattr(type(figure), 'savefig',
                        lambda self, *a, **k: (_ for _ in ()).throw(OSError(errno.EIO, 'I/O')))
    with pytest.raises(FlappingInputError, match='fig.png'):
        paper_figures._save(figure, target)
    assert target.read_bytes() == b'old complete figure'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['fig.png']


def test_restart_with_publisher_gids(tmp_path):
    # Contract 2: a restarted rig is a new DDS participant, so every publisher has a new GID.
    from flapping_ros.recording.traces import read_run_traces
    paths = [tmp_path / 'a', tmp_path / 'b']
    for where, v, wall in ((paths[0], ip.values(), 0.0),
                           (paths[1], ip.values(re_f=300.0, amplitude=0.5), 4.0)):
        writer = ip.open_bag(where)
        ip.InProcessRig(writer, v, wall_s=wall).advance(60)
        writer.close()
    one, two = read_run_traces(MergedBag(paths, ['0f' * 12, 'a1' * 12]))
    assert (one.run, one.cause, two.run, two.cause) == (1, 'first', 2, 'restart')
    assert one.publisher_gid != two.publisher_gid and one.node == two.node == '/flapping_sim'
    assert [p.re_f for p in one.parameters] == [1e4]
    assert [(p.re_f, p.amplitude) for p in two.parameters] == [(300.0, 0.5)]
    assert one.first_wall_ns < two.first_wall_ns


def test_segment_outside_the_solver_limits_has_no_number_and_says_why(tmp_path, capsys,
                                                                       monkeypatch):
    """A segment the solvers refuse (e.g. A/M beyond 1e3 from a real rig's bag) gets a row with
    no St, no tau' and the solver's reason; the other rows and the exit code stand."""
    import flapping_ros.recording.segment_results as sa
    path = tmp_path / 'bag'
    writer = ip.open_bag(path)
    rig = ip.InProcessRig(writer, ip.values())
    rig.advance(30)
    writer.close()
    real = sa.predict

    def refuse(parameters, initial_speed):
        real(parameters, initial_speed)          # the real solver would answer here ...
        raise FlappingInputError('A/M = 2e+04 is beyond the solvers\' limit 1e3')

    monkeypatch.setattr(sa, 'predict', refuse)
    (row,) = _analyze_json(path, capsys)[0]['segments']
    assert row['state'] == 'unanswered' and row['model_state'] == 'unanswered'
    for key in ('strouhal', 're_u', 'tau_fit', 'tau_model', 'model_strouhal', 'last_strouhal'):
        assert row[key] is None, key
    assert "beyond the solvers' limit" in row['settle_note']
    code = cli.main(['analyze', str(path), '--no-figures', '-q'])
    out = capsys.readouterr()
    assert code == 0 and 'Traceback' not in out.err
    (row,) = analyze_table(out.out)
    assert (float(row['Re_f']), row['state']) == (1e4, 'unanswered'), row
    assert [row[k] for k in ('tau_fit', 'tau_model', 'St', 'St_model', 'dSt', 'Re_U',
                             'Re_U_model')] == ['-'] * 7, row
