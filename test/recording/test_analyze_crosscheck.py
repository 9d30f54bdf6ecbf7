"""Randomized cross-check of ``analyze`` (issue 12.8): every row right, or explicitly unanswered.

Seeded draws of recordings built in this process (inprocess_rig: the LiveRig engine driven as
the sim node drives it, real ROS messages, BagWriter): one or two runs (a restart), random
changes of re_f, amplitude, mass, initial_speed and publish rate, resets, pauses, one-by-one
parameter calls at one stamp, and skipped publish stamps. Each recording is analysed and every
row is compared with what the driver knows the rig did, through computations that share nothing
with the analysis: the return map's terminal state from the rig's own v_x' at the segment's first
stroke start (St within 1 %), the Floquet tau' (within 2 %), the driver's count of skipped stamps
(exact). A row may instead say why it has no number (undersampled, not settled, no linear
regime); the draw as a whole must answer enough rows that the check is not empty.
"""
import numpy as np
import pytest
from helpers import inprocess_rig as ip

from flapping_ros.model.return_map import terminal_state
from flapping_ros.model.stability import tau_prime
from flapping_ros.recording.analysis import analyze_bag
from flapping_ros.util.errors import FlappingInputError

SEEDS = range(8)
RE_F = (10.0, 15.0, 60.0, 300.0, 1e3, 1e4)     # away from the hysteresis window 18..25
AMPLITUDE = (0.5, 1.0, 2.0)
MASS = (0.5, 1.0, 2.0)
SAMPLES_PER_STROKE = (4, 5, 8, 10, 20, 40)     # dt 1/400: 400 steps per stroke
DT = 1.0 / 400


def _start_values(rng):
    while True:
        values = ip.values(dt=DT, re_f=float(rng.choice(RE_F)),
                           amplitude=float(rng.choice(AMPLITUDE)),
                           mass=float(rng.choice(MASS)),
                           publish_rate_hz=float(rng.choice(SAMPLES_PER_STROKE)))
        try:
            ip.SimSettings.from_mapping(values)
            return values
        except FlappingInputError:
            continue


def _try_set(rig, one_by_one=False, **changes):
    try:
        (rig.set_one_by_one if one_by_one else rig.set)(**changes)
    except FlappingInputError:
        pass                        # refused by the rig (e.g. RK4 step unstable): as the sim


def draw(path, seed):
    """One random recording; returns (truth stretches, skipped stamps per run)."""
    rng = np.random.default_rng(seed)
    writer = ip.open_bag(path)
    truth, missing, wall = [], {}, 0.0
    for run in range(1, int(rng.integers(1, 3)) + 1):
        rig = ip.InProcessRig(writer, _start_values(rng), wall_s=wall + 0.3, run=run,
                              truth=truth)
        rig.advance(float(rng.uniform(25, 60)))
        for _ in range(int(rng.integers(1, 4))):
            kind = rng.choice(['re_f', 'amplitude', 'mass', 'reset', 'pause', 'rate', 'pair',
                               'holes'])
            skip = ()
            if kind == 're_f':
                _try_set(rig, re_f=float(rng.choice(RE_F)))
            elif kind == 'amplitude':
                _try_set(rig, amplitude=float(rng.choice(AMPLITUDE)))
            elif kind == 'mass':
                _try_set(rig, mass=float(rng.choice(MASS)))
            elif kind == 'reset':
                _try_set(rig, initial_speed=float(rng.choice([0.01, 0.1, 0.5])))
                rig.reset()
            elif kind == 'pause':
                rig.pause(float(rng.uniform(0.5, 5.0)))
            elif kind == 'rate':
                _try_set(rig, publish_rate_hz=float(rng.choice(SAMPLES_PER_STROKE)))
            elif kind == 'pair':
                _try_set(rig, one_by_one=True, re_f=float(rng.choice(RE_F)),
                         mass=float(rng.choice(MASS)))
            else:
                start = int(rng.integers(5, 100))
                skip = set(range(start, start + int(rng.integers(1, 6))))
            rig.advance(float(rng.uniform(15, 55)), skip=skip)
        rig.stop()
        missing[run] = rig.missing
        wall = rig.wall_s
    writer.close()
    return truth, missing


@pytest.fixture(scope='module')
def answered():
    """What the draws of this module answered, counted across them (read by the last test)."""
    return {'st': 0, 'tau': 0, 'stationary': 0, 'undersampled': 0, 'rows': 0, 'seeds': 0}


@pytest.mark.slow
@pytest.mark.parametrize('seed', SEEDS)
def test_random_recordings(tmp_path, seed, answered):
    truth, missing = draw(tmp_path / 'bag', seed)
    analysis = analyze_bag(tmp_path / 'bag')
    stretches = [s for s in truth if s.end_s > s.start_s and s.samples >= 2]
    rows = analysis.results
    assert len(rows) == len(stretches), (rows, stretches)
    for row, stretch in zip(rows, stretches):
        where = f'seed {seed} run {row.run} segment {row.index}'
        assert row.run == stretch.run, where
        assert (row.re_f, row.amplitude, row.mass) == (
            stretch.re_f, stretch.amplitude, stretch.mass), where
        assert stretch.start_s - 1e-9 <= row.time_start_s <= stretch.start_s + 0.26, where
        if row.strouhal is not None or row.state == 'stationary':
            assert row.settled, where
            assert stretch.v_at_stroke_start is not None, where
            exact = terminal_state(row.mass, row.amplitude, row.re_f,
                                   v0=max(abs(stretch.v_at_stroke_start), 1e-300))
            if row.state == 'stationary':
                assert exact.branch is None, where
                answered['stationary'] += 1
            else:
                assert row.strouhal == pytest.approx(exact.strouhal, rel=0.01), where
                answered['st'] += 1
        else:
            assert row.strouhal is None and row.settle_note, where
            assert row.state in ('not settled', 'undersampled'), where
        if row.tau_fit is not None:
            assert row.tau_fit == pytest.approx(tau_prime(row.mass, row.amplitude, row.re_f),
                                                rel=0.02), where
            answered['tau'] += 1
        else:
            assert row.tau_note.startswith("no tau'"), where
        if row.state == 'undersampled':
            answered['undersampled'] += 1
    for run in analysis.runs:
        assert run.analysis_missing_stamps == missing[run.run]
        assert run.rig_missing_stamps == missing[run.run]
        assert run.missing_agree is True
    answered['rows'] += len(rows)
    answered['seeds'] += 1


@pytest.mark.slow
def test_the_draws_answered_numbers(answered):
    """Not an empty check: across all the draws, St and tau' were given and checked."""
    if answered['seeds'] < len(SEEDS):
        pytest.skip('runs only after every draw above')
    print('cross-check answered:', answered)
    assert answered['st'] >= 6 and answered['tau'] >= 5 and answered['stationary'] >= 1, answered
