"""The analysis' own cubic Hermite interpolation against scipy.interpolate.CubicHermiteSpline.

What recording.half_strokes needs: x' (and v_x') at the half-stroke boundaries of a segment
from samples (t', x', v_x'), NaN where a boundary falls in a sample interval longer than the
allowed gap. Both are timed, in the same process, on the same samples and query times: the own
:func:`~flapping_ros.recording.half_strokes.hermite` and CubicHermiteSpline (built on the
samples, evaluated at the boundaries, with the same gap mask added). Accuracy against the
exact values of an analytic signal shaped like a recorded flight, x'(t') = U t' + a sin(4 pi t')
+ b sin(8 pi t' + 1) (half-stroke wobble and a harmonic), on a slightly jittered sample grid.

    python benchmarks/bench_hermite.py [--repeat N]
"""
import argparse
import time

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from flapping_ros.recording.half_strokes import hermite
from flapping_ros.recording.sampling import GAP_TOLERANCE

U, A1, A2 = 0.8, 0.05, 0.01


def signal(t):
    """x'(t'), v_x'(t') of the analytic test signal."""
    x = U * t + A1 * np.sin(4 * np.pi * t) + A2 * np.sin(8 * np.pi * t + 1.0)
    v = U + 4 * np.pi * A1 * np.cos(4 * np.pi * t) + 8 * np.pi * A2 * np.cos(8 * np.pi * t + 1.0)
    return x, v


def scipy_hermite(t, x, v, at, max_gap):
    """The same answer through CubicHermiteSpline (value, derivative) plus the gap mask."""
    spline = CubicHermiteSpline(t, x, v, extrapolate=False)
    value, speed = spline(at), spline(at, 1)
    i = np.clip(np.searchsorted(t, at, side='right') - 1, 0, len(t) - 2)
    bad = (at < t[0]) | (at > t[-1]) | (t[i + 1] - t[i] > max_gap * (1.0 + GAP_TOLERANCE))
    value[bad] = np.nan
    speed[bad] = np.nan
    return value, speed


def best_time(function, repeat):
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=20, help='timing repeats (best of)')
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"{'strokes':>7} {'samples/stroke':>14} {'samples':>8} {'queries':>7} "
          f"{'own [ms]':>9} {'scipy [ms]':>10} {'scipy/own':>9} {'x err own':>9} "
          f"{'x err scipy':>11} {'own-scipy':>9} {'v err own':>9} {'v err scipy':>11}")
    for strokes, per_stroke in ((60, 5), (60, 20), (60, 100), (600, 1000)):
        n = strokes * per_stroke
        step = 1.0 / per_stroke
        t = np.arange(n) * step + rng.uniform(-0.2, 0.2, n) * step
        t.sort()
        x, v = signal(t)
        at = (np.arange(1, 2 * strokes - 1) + 0.5 - 0.13) / 2.0   # half-stroke boundaries
        exact_x, exact_v = signal(at)
        gap = 1.5 * step
        own = hermite(t, x, v, at, gap)
        ref = scipy_hermite(t, x, v, at, gap)
        t_own = best_time(lambda: hermite(t, x, v, at, gap), args.repeat)
        t_scipy = best_time(lambda: scipy_hermite(t, x, v, at, gap), args.repeat)
        x_own, x_scipy = np.nanmax(np.abs(own[0] - exact_x)), np.nanmax(np.abs(ref[0] - exact_x))
        same = np.nanmax(np.abs(own[0] - ref[0]))
        v_own, v_scipy = np.nanmax(np.abs(own[1] - exact_v)), np.nanmax(np.abs(ref[1] - exact_v))
        assert np.array_equal(np.isnan(own[0]), np.isnan(ref[0]))
        print(f'{strokes:7d} {per_stroke:14d} {n:8d} {at.size:7d} {1e3 * t_own:9.3f} '
              f'{1e3 * t_scipy:10.3f} {t_scipy / t_own:9.1f} {x_own:9.1e} {x_scipy:11.1e} '
              f'{same:9.1e} {v_own:9.1e} {v_scipy:11.1e}')
    print('x err: largest |x\' - exact| at the boundaries; own-scipy: largest difference of the '
          'two interpolants; v err: of v_x\' (own: linear between samples, scipy: derivative '
          'of the cubic)')


if __name__ == '__main__':
    main()
