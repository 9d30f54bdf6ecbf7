"""Issue 12.1 in real processes: the recorder keeps running while the rig is restarted.

A recorder, then ``sim`` (M = A = 1, Re_f = 1e4) run to t = 60 s; SIGTERM; ``sim -p re_f:=300
-p amplitude:=0.5`` run to t = 90 s. Both rigs start at real time until the recorder has them,
then run at 10 times real time. ``flapping-ros analyze`` must see two runs and give each its
own numbers, checked against the return map and the Floquet tau' (independent of the bag): St
within 1 %, tau' within 2 %, or a row without a number that says why.
"""
import json
import signal
import subprocess

import pytest
from helpers.processes import (
    ProcessGroup,
    child_env,
    next_domain_id,
    venv_bin,
    with_process_tails,
)
from helpers.sim_driver import DRIVER_ERRORS, Driver

from flapping_ros.model.return_map import terminal_state
from flapping_ros.model.stability import tau_prime

pytestmark = [pytest.mark.ros, pytest.mark.live, pytest.mark.slow]

RTF = 10.0


def _sim(start, re_f, amplitude):
    return start([venv_bin('sim'), '--ros-args', '-p', 'real_time_factor:=1.0',
                  '-p', f're_f:={re_f}', '-p', f'amplitude:={amplitude}', '-p', 'dt:=0.002',
                  '-p', 'publish_rate_hz:=100.0', '-p', 'diagnostics_rate_hz:=10.0'])


def _run_to(driver, seconds):
    driver.connect()
    driver.wait_sim_time(0.0)
    driver.set_parameter('real_time_factor', RTF)
    driver.wait_sim_time(seconds, timeout=120.0)


@pytest.fixture(scope='module')
def restarted_live(tmp_path_factory):
    root = tmp_path_factory.mktemp('restart_live')
    domain = next_domain_id()
    env = child_env(domain)
    group = ProcessGroup(env, cwd=root)
    start, started = group.start, group.started
    driver = Driver(domain)
    try:
        recorder = start([venv_bin('record'), '-o', 'bag'])
        recorder.wait_for('recording to')
        first = _sim(start, 1e4, 1.0)
        recorder.wait_for(r'subscribed to /odom')
        recorder.wait_for(r'subscribed to /rig/parameters')
        _run_to(driver, 60.0)
        first.signal(signal.SIGTERM)
        assert first.wait(30) is not None
        driver.sim_time = -1.0
        _sim(start, 300.0, 0.5)
        _run_to(driver, 90.0)
        recorder.signal(signal.SIGTERM)
        assert recorder.wait(30) == 0, recorder.output
        return root / 'bag'
    except DRIVER_ERRORS as error:
        raise with_process_tails(error, started) from None
    finally:
        driver.close()
        group.kill_all()


def test_live_restart_is_two_runs_with_their_own_numbers(restarted_live, tmp_path):
    result = subprocess.run([venv_bin('flapping-ros'), 'analyze', str(restarted_live), '--json',
                             '--no-figures', '-q'], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert [(r['run'], r['cause']) for r in report['runs']] == [(1, 'first'), (2, 'restart')]
    assert all(r['node'] == '/flapping_sim' for r in report['runs'])
    rows = report['segments']
    assert {(r['run'], r['re_f'], r['amplitude']) for r in rows} == {(1, 1e4, 1.0),
                                                                     (2, 300.0, 0.5)}
    answered = 0
    for row in rows:
        exact = terminal_state(1.0, row['amplitude'], row['re_f']).strouhal
        if row['strouhal'] is not None:
            assert row['strouhal'] == pytest.approx(exact, rel=0.01), row
            answered += 1
        else:
            assert row['settle_note'], row
        if row['tau_fit'] is not None:
            assert row['tau_fit'] == pytest.approx(
                tau_prime(1.0, row['amplitude'], row['re_f']), rel=0.02), row
        else:
            assert row['tau_note'].startswith("no tau'"), row
    # Run 1 at Re_f = 1e4 settles within 60 periods (tau' = 2.5): it must be answered.
    run1 = [r for r in rows if r['run'] == 1]
    assert run1[-1]['strouhal'] is not None, run1[-1]
    assert answered >= 1
