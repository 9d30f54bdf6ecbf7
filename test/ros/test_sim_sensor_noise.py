"""A realistic force sensor on the rig (issue 10 item 2) and calibration end to end on it.

ROS-free: the parameters' checks and :mod:`flapping_ros.rig.sensor_noise` against its documented
contract (z = numpy.random.default_rng([seed, steps]).standard_normal(4), written out here).

Real processes (one run shared by the tests below, ~10 s of wall time): two rigs /a and /b with
altered constants (c_l_i 4.5, c_d_pi2_hr 2.0 from a parameter file), force_noise_std 0.02 N and
the same noise_seed; /b also has force_bias 0.05 N, and near the end its noise is switched off
live (``ros2 param set``), after two refused requests. Each is recorded by its own recorder.
The bags are read with ``rosbags`` (an independent reader) and checked against:

* odom: an in-process LiveRig run of the same settings WITHOUT noise, at every recorded stamp
  (equal to the last bit), and /a's odom equals /b's at their common stamps;
* wrenches: their noise (published minus the exact force of that noise-free run) is the
  contract's draws times force_noise_std plus force_bias; statistically, the published minus
  the force of the paper's literal eq. 2.4 (test/paper_reference.py) at the recorded velocities
  has mean force_bias and standard deviation force_noise_std; /b - /a = force_bias exactly;
* ``flapping-ros calibrate recording`` on /a's bag recovers c_l_i and c_d_pi2_hr within three
  standard errors.
"""
import json
import math
import signal
import subprocess
import time

import numpy as np
import paper_reference as ref
import pytest
from helpers.processes import (
    ManagedProcess,
    child_env,
    next_domain_id,
    venv_bin,
    with_process_tails,
)

from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.sensor_noise import measured_forces
from flapping_ros.rig.settings import SimSettings
from flapping_ros.util.errors import FlappingInputError

STD, BIAS, SEED = 0.02, 0.05, 11
TRUTH = {'c_l_i': 4.5, 'c_d_pi2_hr': 2.0}
PARAMS_FILE = f"""/**/flapping_sim:
  ros__parameters:
    c_l_i: 4.5
    c_d_pi2_hr: 2.0
    force_noise_std: {STD}
    noise_seed: {SEED}
"""
# Flying (v_x'(0) = 10, near the terminal speed) at Re_f 3000: Re 9e3..3e4 (quasi-steady range),
# attack angles 4..65 deg. 250 stamps per wall second at 5 x real time: one every 20 steps.
RIG_ARGS = ['-p', 'real_time_factor:=5.0', '-p', 'publish_rate_hz:=250.0', '-p', 're_f:=3000.0',
            '-p', 'initial_speed:=10.0', '-p', 'publish_clock:=false',
            '-p', 'diagnostics_rate_hz:=5.0']
SIM_SECONDS = 30.0        # at least this long, and at least RECORDED after both recorders match
RECORDED = 24.0
NOISE_OFF_BEFORE_END = 4.0   # /b: force_noise_std -> 0 this long (sim time) before the end
TOPICS = ('odom', 'wrench/lift', 'wrench/drag', 'wrench/aero', 'rig/parameters', '/diagnostics')


def contract_draws(seed, steps):
    """The documented noise draws, written out independently of sensor_noise.py."""
    return np.random.default_rng([seed, steps]).standard_normal(4)


# --- ROS-free ---------------------------------------------------------------------------------
def test_noise_parameters_are_checked():
    s = SimSettings()
    assert (s.force_noise_std, s.force_bias, s.noise_seed) == (0.0, 0.0, 0.0)
    ok = s.replace(force_noise_std=0.5, force_bias=-0.1, noise_seed=7)
    assert (ok.force_noise_std, ok.force_bias, ok.noise_seed) == (0.5, -0.1, 7.0)
    for name, value, words in (('force_noise_std', -0.01, 'out of range'),
                               ('force_noise_std', math.nan, 'finite'),
                               ('force_bias', math.inf, 'finite'),
                               ('noise_seed', 1.5, 'whole number'),
                               ('noise_seed', -1, 'out of range'),
                               ('noise_seed', 2.0 ** 40, 'out of range')):
        with pytest.raises(FlappingInputError) as info:
            s.replace(**{name: value})
        assert name in str(info.value) and words in str(info.value), str(info.value)
    # The physics does not see them: the same trajectory with and without.
    plain, noisy = LiveRig(s), LiveRig(ok)
    plain.advance(1234)
    noisy.advance(1234)
    assert plain.sample() == noisy.sample()


def test_measured_forces_follow_the_contract():
    lift, drag = (0.3, -1.2), (-0.25, 0.04)
    assert measured_forces(lift, drag, 5, 0.0, 0.0, 3) == (lift, drag, (0.3 - 0.25, -1.2 + 0.04))
    steps = np.arange(0, 40000, 7)
    noise = np.array([np.subtract(sum(measured_forces(lift, drag, int(n), 0.1, 0.02, 3)[:2],
                                      ()), lift + drag) for n in steps])
    expected = np.array([0.1 * contract_draws(3, int(n)) + 0.02 for n in steps])
    np.testing.assert_allclose(noise, expected, rtol=0, atol=1e-15)
    # White: per-component mean, std, no correlation between components or successive states.
    z = (noise - 0.02) / 0.1
    assert np.all(np.abs(z.mean(axis=0)) < 5 / math.sqrt(len(steps)))
    assert np.all(np.abs(z.std(axis=0) - 1.0) < 0.05)
    corr = np.corrcoef(np.hstack([z[1:], z[:-1]]).T)
    assert np.max(np.abs(corr - np.eye(8))) < 0.06
    # aero is the sum of the measured lift and drag; another seed gives other noise.
    l, d, a = measured_forces(lift, drag, 99, 0.1, 0.02, 3)
    assert a == (l[0] + d[0], l[1] + d[1])
    assert measured_forces(lift, drag, 99, 0.1, 0.02, 4) != (l, d, a)


# --- real processes ---------------------------------------------------------------------------
class Follower:
    """An rclpy node in this process: follows both rigs' sim time (diagnostics stamps) and sets
    their parameters as ``ros2 param set`` does."""

    def __init__(self, domain):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('test_noise_follower', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = {'/a': -1.0, '/b': -1.0}
        self.diagnostics = {}
        # Both rigs report on the absolute /diagnostics; each status names its rig by
        # hardware_id (the node's full name).
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 10)

    def _on(self, message):
        stamp = message.header.stamp
        for status in message.status:
            ns = status.hardware_id.rsplit('/', 1)[0]
            if ns in self.sim_time and status.hardware_id == f'{ns}/flapping_sim':
                self.sim_time[ns] = max(self.sim_time[ns], stamp.sec + stamp.nanosec * 1e-9)
                self.diagnostics[ns] = {kv.key: kv.value for kv in status.values}

    def wait_sim_time(self, seconds, timeout=60.0):
        deadline = time.monotonic() + timeout
        while min(self.sim_time.values()) < seconds:
            assert time.monotonic() < deadline, f'sim time stuck at {self.sim_time}'
            self.executor.spin_once(timeout_sec=0.05)

    def set_parameter(self, ns, name, value, timeout=20.0):
        """Returns the SetParametersResult of one parameter."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        client = self.node.create_client(SetParameters, f'{ns}/flapping_sim/set_parameters')
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            assert time.monotonic() < deadline, f'no {ns}/flapping_sim/set_parameters'
            self.executor.spin_once(timeout_sec=0.05)
        future = client.call_async(SetParameters.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=value))]))
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.result() is not None, f'no answer to setting {name}'
        return future.result().results[0]

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def _read_bag(path, ns):
    """{topic suffix: {stamp_ns: fields}} and the rig/parameters events, read by rosbags
    (diagnostics: the statuses of the rig in ``ns``, by hardware_id)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    out = {'odom': {}, 'lift': {}, 'drag': {}, 'aero': {}, 'events': [], 'diagnostics': []}
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            kind = connection.topic.rsplit('/', 1)[1]
            if kind == 'parameters':
                values = {p.name: p.value.double_value for p in msg.new_parameters
                          if p.value.type == 3}
                out['events'].append((msg.stamp.sec * 10**9 + msg.stamp.nanosec, values))
                continue
            if kind == 'diagnostics':
                out['diagnostics'].extend(
                    {kv.key: kv.value for kv in status.values} for status in msg.status
                    if status.hardware_id == f'{ns}/flapping_sim')
                continue
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if kind == 'odom':
                p, v = msg.pose.pose.position, msg.twist.twist.linear
                out['odom'][stamp] = (p.x, p.z, v.x, v.z, p.y, v.y)
            else:
                f, t = msg.wrench.force, msg.wrench.torque
                out[kind][stamp] = (f.x, f.z, f.y, t.x, t.y, t.z)
    return out


@pytest.fixture(scope='module')
def noisy_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp('noise'))


def _run(root):
    domain = next_domain_id()
    env = child_env(domain)
    (root / 'rig.yaml').write_text(PARAMS_FILE)
    started = []

    def start(*cmd):
        process = ManagedProcess([str(c) for c in cmd], env, cwd=root)
        started.append(process)
        return process

    follower = Follower(domain)
    try:
        recorders = {ns: start(venv_bin('record'), '-o', ns[1:], *TOPICS, '--ros-args',
                               '-r', f'__ns:={ns}') for ns in ('/a', '/b')}
        for process in recorders.values():
            process.wait_for('recording to')
        sims = {ns: start(venv_bin('sim'), '--ros-args', '--params-file', root / 'rig.yaml',
                          *RIG_ARGS, '-r', f'__ns:={ns}', *extra)
                for ns, extra in (('/a', ()), ('/b', ('-p', f'force_bias:={BIAS}')))}
        for ns, process in recorders.items():
            for topic in TOPICS[:5]:
                process.wait_for(f'subscribed to {ns}/{topic} ')
        follower.wait_sim_time(0.0)
        end = max(SIM_SECONDS, min(follower.sim_time.values()) + RECORDED)
        follower.wait_sim_time(end - NOISE_OFF_BEFORE_END)
        refused = [follower.set_parameter('/b', 'force_noise_std', value)
                   for value in (-0.01, math.nan)]
        accepted = follower.set_parameter('/b', 'force_noise_std', 0.0)
        follower.wait_sim_time(end)
        diagnostics = dict(follower.diagnostics)
        for process in recorders.values():
            process.signal(signal.SIGTERM)
            assert process.wait(30) == 0, process.output
        alive = {ns: process.proc.poll() is None for ns, process in sims.items()}
        for process in sims.values():
            process.signal(signal.SIGINT)
            process.wait(30)
        return {'root': root, 'refused': refused, 'accepted': accepted, 'alive': alive,
                'diagnostics': diagnostics, 'sim_output': {n: p.output for n, p in sims.items()},
                'bags': {ns: _read_bag(root / ns[1:], ns) for ns in ('/a', '/b')}}
    except AssertionError as error:
        raise with_process_tails(error, started) from None
    finally:
        follower.close()
        for process in started:
            process.kill()


def _noise_free_settings(bag):
    first = bag['events'][0][1]
    kept = ('re_f', 'amplitude', 'mass', 'initial_speed', 'dt', 'chord', 'span', 'frequency',
            'density', 'alpha_s', 'delta_s', 'c_l_i', 'c_d_0_ft', 'c_d_0_sf', 'c_d_i', 'c_l_pi4',
            'c_d_pi2_hr', 'c_d_pi2_lr')
    return SimSettings.from_mapping({name: first[name] for name in kept})


def _noise_off_stamp(bag):
    """Stamp of the rig/parameters event in which force_noise_std became 0 (or None)."""
    for stamp, values in bag['events']:
        if values.get('force_noise_std') == 0.0:
            return stamp
    return None


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
def test_live_changes_and_refusals(noisy_run):
    assert noisy_run['alive'] == {'/a': True, '/b': True}
    for result, word in zip(noisy_run['refused'], ('out of range', 'nan')):
        assert not result.successful and 'force_noise_std' in result.reason, result.reason
        assert word in result.reason
    assert noisy_run['accepted'].successful, noisy_run['accepted'].reason
    for ns, bias in (('/a', 0.0), ('/b', BIAS)):
        events = noisy_run['bags'][ns]['events']
        assert events[0][1]['force_noise_std'] == STD and events[0][1]['noise_seed'] == SEED
        assert events[0][1]['force_bias'] == bias and events[0][1]['c_l_i'] == 4.5
        values = noisy_run['bags'][ns]['diagnostics'][0]
        assert float(values['force_noise_std']) == STD and float(values['force_bias']) == bias
        assert int(values['noise_seed']) == SEED
        assert 'Traceback' not in noisy_run['sim_output'][ns]
    assert _noise_off_stamp(noisy_run['bags']['/a']) is None
    assert _noise_off_stamp(noisy_run['bags']['/b']) is not None
    assert float(noisy_run['diagnostics']['/b']['force_noise_std']) == 0.0


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
@pytest.mark.parametrize('ns', ['/a', '/b'])
def test_noise_is_on_the_wrenches_only_and_reproducible(noisy_run, ns):
    bag = noisy_run['bags'][ns]
    bias = BIAS if ns == '/b' else 0.0
    off = _noise_off_stamp(bag) or math.inf
    stamps = sorted(set(bag['odom']) & set(bag['lift']) & set(bag['drag']) & set(bag['aero']))
    assert len(stamps) > 1000 and len(stamps) >= 0.98 * len(bag['odom'])
    rig = LiveRig(_noise_free_settings(bag))       # the same physics, without any noise
    noise, after = [], []
    for stamp in stamps:
        steps, rest = divmod(stamp, 10**6)          # dt / f = 1 ms per step
        assert rest == 0
        rig.advance(steps - rig.steps)
        exact = rig.sample()
        assert bag['odom'][stamp][:4] == exact.position_m + exact.velocity_m_s, stamp
        lift, drag, aero = (bag[k][stamp] for k in ('lift', 'drag', 'aero'))
        assert lift[2:] == drag[2:] == aero[2:] == (0.0,) * 4          # y and torques
        assert aero[:2] == pytest.approx(np.add(lift[:2], drag[:2]), abs=1e-12)
        measured = np.subtract(lift[:2] + drag[:2], exact.lift_n + exact.drag_n)
        if stamp < off:
            np.testing.assert_allclose(measured, STD * contract_draws(SEED, steps) + bias,
                                       rtol=0, atol=1e-12, err_msg=str(stamp))
            noise.append(measured)
        elif stamp > off:
            after.append(measured)
    assert len(noise) > 600
    if ns == '/b':
        assert len(after) > 20
        np.testing.assert_allclose(after, bias, rtol=0, atol=1e-12)


def _paper_forces(bag, stamps):
    """Lift and drag (x, z) [N] of the paper's eq. 2.4 (literal transcription) at the recorded
    velocities, with the rig's plate, fluid and altered constants."""
    first = bag['events'][0][1]
    chord, span, f, rho = (first[k] for k in ('chord', 'span', 'frequency', 'density'))
    re_f, amplitude = first['re_f'], first['amplitude']
    out = []
    for stamp in stamps:
        vx, vz = bag['odom'][stamp][2:4]
        speed = math.hypot(vx, vz)
        alpha = math.atan2(abs(vz), abs(vx))
        re = re_f / amplitude * speed / (chord * f)
        c_l = math.copysign(1.0, vx * vz) * ref.c_l(alpha, re)
        c_d = ref.c_d(alpha, re)
        scale = 0.5 * rho * chord * span * speed
        out.append((scale * c_l * vz, -scale * c_l * vx, -scale * c_d * vx, -scale * c_d * vz))
    return np.array(out)


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
def test_wrench_noise_statistics_and_same_seed(noisy_run, monkeypatch):
    monkeypatch.setattr(ref, 'C_L_I', TRUTH['c_l_i'])
    monkeypatch.setattr(ref, 'C_D_PI2_HR', TRUTH['c_d_pi2_hr'])
    a, b = noisy_run['bags']['/a'], noisy_run['bags']['/b']
    off = _noise_off_stamp(b) or math.inf
    for bag, bias in ((a, 0.0), (b, BIAS)):
        stamps = sorted(s for s in set(bag['odom']) & set(bag['lift']) & set(bag['drag'])
                        if s < off)
        published = np.array([bag['lift'][s][:2] + bag['drag'][s][:2] for s in stamps])
        residual = published - _paper_forces(bag, stamps)
        n = len(stamps)
        assert n > 600
        # Generous bounds that still fail for a missing, doubled or un-biased noise.
        assert np.all(np.abs(residual.mean(axis=0) - bias) < 5 * STD / math.sqrt(n)), \
            residual.mean(axis=0)
        assert np.all(np.abs(residual.std(axis=0) / STD - 1.0) < 0.1), residual.std(axis=0)
        corr = np.corrcoef(residual.T)
        assert np.max(np.abs(corr - np.eye(4))) < 0.15
    # Same seed, same stamps: same noise (b - a = the bias), same odom (no noise in physics).
    common = sorted(set(a['lift']) & set(b['lift']) & set(a['drag']) & set(b['drag']))
    common = [s for s in common if s < off]
    assert len(common) > 500, (len(common), len(a['lift']), len(b['lift']))
    for s in common:
        assert a['odom'][s] == b['odom'][s]
        diff = np.subtract(b['lift'][s][:2] + b['drag'][s][:2], a['lift'][s][:2] + a['drag'][s][:2])
        np.testing.assert_allclose(diff, BIAS, rtol=0, atol=1e-12)


@pytest.mark.ros
@pytest.mark.live
@pytest.mark.slow
def test_calibrate_recording_recovers_the_rigs_constants(noisy_run, capsys):
    out = noisy_run['root'] / 'fit'
    result = subprocess.run(
        [venv_bin('flapping-ros'), 'calibrate', 'recording', str(noisy_run['root'] / 'a'),
         '--free', 'c_l_i,c_d_pi2_hr', '--out', str(out), '--json', '--no-progress'],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert 'weighted by the recorded force_noise_std' in result.stderr
    assert doc['covariance_scale'] == 'measurement sigmas' and doc['samples_used'] > 1000
    with capsys.disabled():
        print('\ncalibrate recording (truth c_l_i 4.5, c_d_pi2_hr 2.0, force_noise_std '
              f'{STD} N, {doc["samples_used"]} samples): ' + ', '.join(
                  f'{n} = {doc["constants"][n]:.4f} +- {doc["standard_errors"][n]:.4f}'
                  for n in TRUTH))
    for name, truth in TRUTH.items():
        estimate, se = doc['constants'][name], doc['standard_errors'][name]
        assert 0 < se < 0.03 * truth, (name, se)
        assert abs(estimate - truth) < 3 * se, (name, estimate, se)
    assert doc['success']
