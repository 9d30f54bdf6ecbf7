"""Reading damaged bags: a bad chunk costs that chunk only, and its loss is counted exactly.

Damaged copies are made of intact bags (BagWriter-written, and the live rig's recording):
one flipped bit in one chunk's compressed data, the first chunk's length field set to 2^62, a
cut in the middle of a chunk, the summary and metadata.yaml removed (what SIGKILL leaves). The
reference is independent of flapping_ros's reader: the `mcap` library's chunk indexes and chunk
decoder on the intact original (bag_damage.chunks), which say where each chunk is and which
messages are in it.
"""
import json
import math
import os

import pytest
from helpers import bag_damage

from flapping_ros.bag.reader import BagReader
from flapping_ros.cli import main as cli
from flapping_ros.ros import replay_node
from flapping_ros.util.errors import FlappingInputError


@pytest.fixture(scope='module', params=['zstd', 'lz4', 'none'])
def intact(request, tmp_path_factory):
    path = tmp_path_factory.mktemp('intact') / 'bag'
    mcap_path = bag_damage.write_bag(path, request.param)
    return path, bag_damage.chunks(mcap_path)


def _ours(path):
    reader = BagReader(path)
    return reader, [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)
                    for m in reader.messages(in_log_time_order=False)]


def _expected(chunks, lost):
    return [m for c in chunks if c.index not in lost for m in c.messages]


@pytest.mark.parametrize('which', [0, 'middle', -1])
def test_one_flipped_bit_costs_one_chunk(intact, which, tmp_path):
    path, chunks = intact
    assert len(chunks) > 10
    chunk = chunks[len(chunks) // 2 if which == 'middle' else which]
    bag_damage.copy_bag(path, tmp_path / 'bad', bag_damage.flip_bit(chunk))
    if chunk.index == 0:       # the channel definitions are in the first chunk: the summary
        assert BagReader(tmp_path / 'bad').health.closed     # still has them
    reader, got = _ours(tmp_path / 'bad')
    assert got == _expected(chunks, {chunk.index})
    (damaged,) = reader.health.damaged
    start, end, lost, reason = damaged
    assert (start, end) == (chunk.start, chunk.end + chunk.index_length)
    assert lost == len(chunk.messages) > 0
    assert 'CRC' in reason or 'decompression' in reason
    assert not reader.health.complete and reader.health.truncated_at is None
    assert reader.message_count == len(got)
    counts = {t.name: t.message_count for t in reader.topics.values()}
    assert sum(counts.values()) == len(got)
    assert any(f'bytes {start}-{end}' in w and f'{lost} messages lost' in w
               for w in reader.warnings)


def test_absurd_length_of_the_first_chunk(intact, tmp_path):
    path, chunks = intact
    first = chunks[0]
    bag_damage.copy_bag(path, tmp_path / 'bad', bag_damage.set_length(first, 2 ** 62))
    reader, got = _ours(tmp_path / 'bad')
    assert got == _expected(chunks, {0})
    (damaged,) = reader.health.damaged
    assert damaged.start == first.start and damaged.messages_lost == len(first.messages)
    assert 'length' in damaged.reason


def test_absurd_length_without_a_summary_resynchronises(intact, tmp_path):
    # No chunk index to say where the next chunk starts: the reader scans for it.
    path, chunks = intact
    third, last = chunks[2], chunks[-1]

    def mutate(data):
        data = bag_damage.cut(last.end + last.index_length)(data)    # SIGKILL: no summary
        return bag_damage.set_length(third, 2 ** 62)(data)
    bag_damage.copy_bag(path, tmp_path / 'bad', mutate, keep_metadata=False)
    reader, got = _ours(tmp_path / 'bad')
    assert not reader.health.closed
    assert got == _expected(chunks, {2})
    (damaged,) = reader.health.damaged
    assert damaged.start == third.start
    assert damaged.messages_lost == len(third.messages)   # from the message index records


def test_damage_in_the_first_chunk_of_a_killed_bag_is_named(intact, tmp_path):
    # Without a summary the channel definitions were only in the first chunk: nothing can be
    # decoded, and the error says so (not "no rig topics").
    path, chunks = intact
    first, last = chunks[0], chunks[-1]
    bag_damage.copy_bag(path, tmp_path / 'bad', lambda d: bag_damage.flip_bit(first)(
        bag_damage.cut(last.end + last.index_length)(d)), keep_metadata=False)
    with pytest.raises(FlappingInputError, match=f'bytes {first.start}-.*damaged.*channel '
                       'definitions were in a damaged range'):
        BagReader(tmp_path / 'bad')


def test_truncation_mid_chunk_is_reported_as_truncation(intact, tmp_path):
    path, chunks = intact
    chunk = chunks[len(chunks) // 2]
    bag_damage.copy_bag(path, tmp_path / 'cut', bag_damage.cut(chunk.start + chunk.length // 2))
    reader, got = _ours(tmp_path / 'cut')
    assert got == _expected(chunks, set(range(chunk.index, len(chunks))))
    assert reader.health.truncated_at == chunk.start
    assert not reader.health.damaged and not reader.health.closed
    assert any(f'truncated at byte {chunk.start}' in w for w in reader.warnings)


def test_killed_bag_reads_completely(intact, tmp_path):
    path, chunks = intact
    last = chunks[-1]
    bag_damage.copy_bag(path, tmp_path / 'killed', bag_damage.cut(last.end + last.index_length),
                        keep_metadata=False)
    reader, got = _ours(tmp_path / 'killed')
    assert got == _expected(chunks, set())
    health = reader.health
    assert not health.closed and health.truncated_at is None and not health.damaged


def test_every_chunk_damaged_is_refused_by_replay(intact, tmp_path, capsys):
    path, chunks = intact

    def mutate(data):
        for chunk in chunks:
            data = bag_damage.flip_bit(chunk)(data)
        return data
    bag_damage.copy_bag(path, tmp_path / 'bad', mutate)
    code = replay_node.main([str(tmp_path / 'bad')])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and 'no message can be read' in lines[0], err
    assert f'bytes {chunks[0].start}-' in lines[0] and 'Traceback' not in err


# -- the live rig's recording ---------------------------------------------------------------
def _no_parameter_events(chunk, parameters_channel):
    return all(m[0] != parameters_channel for m in chunk.messages)


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
def test_one_flipped_bit_in_a_rig_recording_every_other_chunk_is_analysed(live_run, tmp_path,
                                                                           capsys):
    from flapping_ros.recording.analysis import analyze_bag

    source = live_run['full']
    (mcap_path,) = source.glob('*.mcap')
    chunks = bag_damage.chunks(mcap_path)
    channels = {topic for topic, _ in bag_damage.all_messages(mcap_path)}
    assert '/odom' in channels
    reader = BagReader(source)
    by_topic = {c.topic: c.id for c in reader.channels.values()}
    # A chunk late in the run, without a rig/parameters message (so the segments stay).
    chunk = [c for c in chunks[len(chunks) // 2:-1]
             if _no_parameter_events(c, by_topic['/rig/parameters'])][0]
    bag_damage.copy_bag(source, tmp_path / 'bad', bag_damage.flip_bit(chunk))
    intact = analyze_bag(source)
    code = cli.main(['analyze', str(tmp_path / 'bad'), '--json', '--no-figures', '-q'])
    out = capsys.readouterr()
    assert code == 0, out.err
    damaged = json.loads(out.out)
    odom_lost = sum(1 for m in chunk.messages if m[0] == by_topic['/odom'])
    assert odom_lost > 0
    assert damaged['bag']['topics']['/odom']['count'] == \
        intact.bag['topics']['/odom']['count'] - odom_lost
    assert damaged['bag']['messages'] == intact.bag['messages'] - len(chunk.messages)
    assert [(s['re_f'], s['t_start']) for s in damaged['segments']] == \
        [(r.re_f, r.t_start) for r in intact.results]
    for bad, good in zip(damaged['segments'], intact.results):
        assert bad['state'] == good.state
        if good.strouhal is not None and math.isfinite(good.strouhal):
            assert bad['strouhal'] == pytest.approx(good.strouhal, rel=1e-2)
        if good.tau_fit is not None:
            assert bad['tau_fit'] == pytest.approx(good.tau_fit, rel=5e-2)
    (line,) = [w for w in out.err.splitlines() if 'damaged' in w]
    assert f'bytes {chunk.start}-{chunk.end + chunk.index_length}' in line
    assert f'{len(chunk.messages)} messages lost' in line
    (health,) = damaged['bag']['health']['damaged']
    assert (health['start'], health['messages_lost']) == (chunk.start, len(chunk.messages))


def test_intact_bag_has_a_clean_bill(intact):
    path, chunks = intact
    reader = BagReader(path)
    assert reader.health.complete and reader.health.closed and not reader.health.damaged
    assert not reader.warnings
    assert reader.message_count == sum(len(c.messages) for c in chunks)
    assert os.path.exists(path / 'metadata.yaml')


def test_a_lost_parameter_change_is_said(tmp_path, capsys):
    from helpers import synthetic_bags
    from mcap.reader import make_reader

    writer, _, _, _ = synthetic_bags.write_synthetic_bag(
        tmp_path / 'rig', [(10.0, 0.0, 10.0), (300.0, 10.0, 12.0)])
    with open(writer.path, 'rb') as stream:
        (parameters,) = [c.id for c in make_reader(stream).get_summary().channels.values()
                         if c.topic == '/rig/parameters']
    chunks = bag_damage.chunks(writer.path)
    holding = [c for c in chunks if any(m[0] == parameters for m in c.messages)]
    chunk = holding[-1]                  # the chunk with the change to Re_f = 300
    assert chunk.index > 0
    bag_damage.copy_bag(tmp_path / 'rig', tmp_path / 'bad', bag_damage.flip_bit(chunk))
    code = cli.main(['analyze', str(tmp_path / 'bad'), '--no-figures', '-q'])
    err = capsys.readouterr().err
    assert code == 0
    (note,) = [line for line in err.splitlines() if 'parameter change' in line]
    assert f'bytes {chunk.start}-' in note and '1 rig/parameters message' in note


def test_a_damaged_summary_is_not_trusted(intact, tmp_path):
    # One flipped bit in the statistics' message count: the footer's summary CRC catches it.
    from mcap.reader import make_reader

    path, chunks = intact
    (mcap_path,) = path.glob('*.mcap')
    data = mcap_path.read_bytes()
    with open(mcap_path, 'rb') as stream:
        count = make_reader(stream).get_summary().statistics.message_count
    statistics = [i for i in range(len(data) - 37) if data[i] == 0x0B
                  and data[i + 9:i + 17] == count.to_bytes(8, 'little')]
    assert len(statistics) == 1

    def mutate(data):
        data[statistics[0] + 9] ^= 1
        return data
    bag_damage.copy_bag(path, tmp_path / 'bad', mutate)
    reader, got = _ours(tmp_path / 'bad')
    assert got == _expected(chunks, set())
    assert reader.message_count == count
    assert not reader.health.closed and reader.health.summary_problem
    assert any('summary section is damaged' in w for w in reader.warnings)


def test_damage_that_is_not_a_chunk_has_an_unknown_loss(intact, tmp_path):
    # The opcode byte of a chunk flipped: without the summary's chunk index the record is no
    # longer known to be a chunk, so the index records after it cannot be trusted to be its
    # own; with the chunk index the loss is exact.
    path, chunks = intact
    chunk, last = chunks[3], chunks[-1]

    def mutate(data):
        data[chunk.start] = 0x66
        return data
    for closed in (True, False):
        bad = tmp_path / f'bad_{closed}'
        bag_damage.copy_bag(path, bad, mutate if closed else lambda d: mutate(
            bag_damage.cut(last.end + last.index_length)(d)), keep_metadata=closed)
        reader, got = _ours(bad)
        assert got == _expected(chunks, {3})
        (damaged,) = reader.health.damaged
        assert damaged.start == chunk.start and 'unknown record opcode 0x66' in damaged.reason
        if closed:
            assert damaged.messages_lost == len(chunk.messages)
        else:
            assert damaged.messages_lost is None
            assert any('an unknown number of messages lost' in w for w in reader.warnings)


def test_fuzzed_damage_never_yields_a_wrong_message_or_count(intact, tmp_path):
    # 60 files with 1-3 random faults each (bit flips, zeroed stretches, overwritten chunk
    # length fields, deleted and inserted bytes, which shift everything after them): every
    # message read is one of the original's, at most once; nothing but a one-line
    # FlappingInputError is raised; the count reported is the count read; and when every loss
    # is known, read + lost = the original's count.
    import random

    path, chunks = intact
    (mcap_path,) = path.glob('*.mcap')
    original = mcap_path.read_bytes()
    every = {m for c in chunks for m in c.messages}
    rng = random.Random(11)
    exact = 0
    for trial in range(60):
        data = bytearray(original)
        for _ in range(rng.randrange(1, 4)):
            at, kind = rng.randrange(8, len(data)), rng.randrange(5)
            if kind == 0:
                data[at] ^= 1 << rng.randrange(8)
            elif kind == 1:
                stretch = min(rng.randrange(1, 300), len(data) - at)
                data[at:at + stretch] = bytes(stretch)
            elif kind == 2:
                chunk = rng.choice(chunks)
                data[chunk.start + 1:chunk.start + 9] = rng.randrange(2 ** 64).to_bytes(
                    8, 'little')
            elif kind == 3:
                del data[at:at + rng.randrange(1, 50)]
            else:
                data[at:at] = bytes(rng.randrange(1, 50))
        bad = tmp_path / f'fuzz{trial}.mcap'
        bad.write_bytes(bytes(data))
        try:
            reader, got = _ours(bad)
        except FlappingInputError as error:
            assert '\n' not in str(error)
            continue
        assert set(got) <= every, trial
        assert len(set(got)) == len(got), trial
        assert reader.message_count == len(got), trial
        health = reader.health
        if health.truncated_at is None and not health.undecodable and all(
                d.messages_lost is not None for d in health.damaged):
            assert len(got) + sum(d.messages_lost for d in health.damaged) == len(every), trial
            exact += 1
    assert exact >= 10            # the exact-count branch was exercised
