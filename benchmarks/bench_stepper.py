"""The live rig's fixed-step RK4 stepper: cost per step and error against solve_ivp.

For dt in {1/100, 1/200, 1/1000} (all land on the stroke reversals) it advances the paper's
case M = A = 1 at Re_f = 1e4 from v_x'(0) = 0.01 (take-off, 10 strokes) and from the periodic
flight state (10 strokes), and compares with solve_ivp (DOP853, rtol 1e-12). The cost per step
is compared with solve_ivp's (LSODA, rtol 1e-10) cost per stroke in the same process.

    python benchmarks/bench_stepper.py
"""
import time

from flapping_ros.model.integrate import FixedStepStepper, reference_run, rk4_step
from flapping_ros.model.return_map import flight_branches


def main():
    case = (1.0, 1.0, 1e4)
    flight = [b for b in flight_branches(*case) if b.stable][0].speed_at_stroke_start
    strokes = 10
    print(f"{'start':>10} {'dt':>8} {'|v err|':>10} {'rel err':>9} {'us/step':>8} "
          f"{'RT factor @1Hz':>15}")
    for label, v0 in (('take-off', 0.01), ('flight', flight)):
        exact = reference_run(*case, float(strokes), v0=v0, method='DOP853', rtol=1e-12,
                              atol=1e-15).y[1, -1]
        for dt in (1 / 100, 1 / 200, 1 / 1000):
            stepper = FixedStepStepper(*case, dt=dt, v0=v0)
            n = int(round(strokes / dt))
            start = time.perf_counter()
            stepper.step(n)
            per_step = (time.perf_counter() - start) / n
            error = abs(stepper.vx - exact)
            # steps per second of a rig flapping at 1 Hz is 1/dt; how many times real time fits:
            print(f'{label:>10} {dt:8.4f} {error:10.2e} {error / abs(exact):9.1e} '
                  f'{per_step * 1e6:8.2f} {1.0 / (per_step / dt):15.0f}')
    start = time.perf_counter()
    reference_run(*case, float(strokes), v0=flight)
    ivp = (time.perf_counter() - start) / strokes
    stepper = FixedStepStepper(*case, dt=1e-3, v0=flight)
    start = time.perf_counter()
    stepper.step(1000 * strokes)
    ours = (time.perf_counter() - start) / strokes
    print(f'\nper stroke: solve_ivp (LSODA, rtol 1e-10) {ivp * 1e3:.1f} ms, stepper at dt=1e-3 '
          f'{ours * 1e3:.1f} ms: ratio {ivp / ours:.2f}')
    # The stepper resolves the stroke reversals (integrate.reversal_step: 8 substeps in the two
    # steps next to each reversal). Baseline in the same process: plain RK4 on every step,
    # what the stepper did before (first order near rest).
    for label, args, v_start in (('flight', case, flight), ('near rest', (1.0, 1.0, 24.5), 1e-6)):
        plain_times, ours_times = [], []
        n = 1000 * strokes
        for _ in range(5):  # interleaved, best of 5: robust against other jobs on the machine
            stepper = FixedStepStepper(*args, dt=1e-3, v0=v_start)
            x, v = 0.0, v_start
            start = time.perf_counter()
            for i in range(n):
                x, v = rk4_step(stepper._accel, i * 1e-3, x, v, 1e-3)
            plain_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            stepper.step(n)
            ours_times.append(time.perf_counter() - start)
        plain, ours = min(plain_times), min(ours_times)
        print(f'{label}, per step at dt=1e-3: plain RK4 {plain / n * 1e6:.2f} us, stepper '
              f'(reversal steps) {ours / n * 1e6:.2f} us: cost ratio {ours / plain:.3f}; a 1 kHz '
              f'rig uses {ours / n * 1e3 * 100:.2f} % of one core for its physics')


if __name__ == '__main__':
    main()
