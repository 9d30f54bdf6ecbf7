"""Chance or bias? z-scores of the recording fit over many noise seeds (no ROS, no bag).

Mimics ``test/ros/test_sim_sensor_noise.py`` offline: the live rig's physics (LiveRig) with
C_L^I = 4.5, C_D^{pi/2,HR} = 2.0, Re_f 3000, v_x'(0) = 10, a stamp every 20 steps for 30 s,
the sensor's noise draws (``rig.sensor_noise``, 0.02 N), the bag reader's C_L/C_D formulas,
quasi-steady filter and sigmas (``studies.recording_coefficients``), and the weighted fit.
Prints the noise-free estimates (any bias of physics, pairing or filter), the mean and
standard deviation of z = (estimate - truth) / SE over ``--runs`` seeds (random 24 s windows),
the fraction of runs with some |z| > 3, and z for seed 11 against the recording's start.

    python benchmarks/coverage_recording_fit.py [--runs 200]
"""
import argparse
import math

import numpy as np

from flapping_ros.model.constants import PAPER
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.sensor_noise import standard_draws
from flapping_ros.rig.settings import SimSettings
from flapping_ros.studies.calibration import CoefficientProblem, calibrate
from flapping_ros.studies.calibration_data import CoefficientData
from flapping_ros.studies.recording_coefficients import MIN_SPEED_FRACTION, RE_RANGE

TRUTH = {'c_l_i': 4.5, 'c_d_pi2_hr': 2.0}
STD, EVERY, SECONDS, WINDOW = 0.02, 20, 30.0, 24.0


def rig_states():
    s = SimSettings(dict(TRUTH, re_f=3000.0, initial_speed=10.0))
    rig = LiveRig(s)
    per_second = s['frequency'] / s['dt'] / EVERY
    rows = []
    for _ in range(int(SECONDS * per_second)):
        rig.advance(EVERY)
        x = rig.sample()
        rows.append((x.steps, *x.velocity_m_s, *x.lift_n, *x.drag_n))
    return s, np.array(rows), per_second


def fit(s, rows, seed, first, count, std=STD):
    steps, vx, vz = rows[:, 0].astype(int), rows[:, 1], rows[:, 2]
    forces = rows[:, 3:7].copy()
    if std:
        forces += std * np.array([standard_draws(seed, n) for n in steps])
    chord, span, f, rho = (s[k] for k in ('chord', 'span', 'frequency', 'density'))
    speed = np.hypot(vx, vz)
    re = s['re_f'] / s['amplitude'] * speed / (chord * f)
    ok = (speed >= MIN_SPEED_FRACTION * 2 * math.pi * s['amplitude'] * chord * f) & \
        (re >= RE_RANGE[0]) & (re <= RE_RANGE[1])
    ok[:first] = False
    ok[first + count:] = False
    q = 0.5 * rho * chord * span * speed[ok] ** 3
    sign = np.where(vx[ok] * vz[ok] < 0, -1.0, 1.0)
    lx, lz, dx, dz = forces[ok].T
    c_l = sign * (lx * vz[ok] - lz * vx[ok]) / q
    c_d = -(dx * vx[ok] + dz * vz[ok]) / q
    sigma = (std or 1e-12) / (q / speed[ok])  # (noise-free: any small sigma)
    data = CoefficientData(np.arctan2(np.abs(vz[ok]), np.abs(vx[ok])), re[ok], c_l, c_d,
                           sigma, sigma, 'offline')
    result = calibrate(CoefficientProblem(data), PAPER, tuple(TRUTH))
    est = np.array([getattr(result.constants, n) for n in TRUTH])
    se = np.array([result.standard_errors[n] for n in TRUTH])
    return est, se, int(ok.sum())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=200)
    args = parser.parse_args()
    s, rows, per_second = rig_states()
    est, _, n = fit(s, rows, 0, 0, len(rows), std=0.0)
    truth = np.array(list(TRUTH.values()))
    print(f'noise-free ({n} samples): estimate - truth = {est - truth}')
    window = int(WINDOW * per_second)
    rng = np.random.default_rng(1)
    z = []
    for k in range(args.runs):
        first = int(rng.integers(0, len(rows) - window))
        est, se, n = fit(s, rows, 1000 + k, first, window)
        z.append((est - truth) / se)
    z = np.array(z)
    for j, name in enumerate(TRUTH):
        print(f'{name}: z mean {z[:, j].mean():+.3f} +- {z[:, j].std() / math.sqrt(len(z)):.3f}'
              f', std {z[:, j].std():.3f}, P(|z| > 3) {np.mean(np.abs(z[:, j]) > 3):.4f}')
    print(f'runs with some |z| > 3: {np.mean(np.any(np.abs(z) > 3, axis=1)):.4f} of {len(z)} '
          f'({window} stamps each; two independent normal z: 0.0054)')
    for start in np.arange(0.0, 8.01, 2.0):
        first = int(start * per_second)
        est, se, n = fit(s, rows, 11, first, len(rows) - first)
        print(f'seed 11, recording from {start:.0f} s ({n} samples): z = '
              + ', '.join(f'{v:+.2f}' for v in (est - truth) / se))


if __name__ == '__main__':
    main()
