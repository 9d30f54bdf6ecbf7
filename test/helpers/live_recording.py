"""The live recording shared by the record, replay and salvage tests (the ``live_run`` fixture).

Real processes on a fresh ROS domain: recorder A (``record -o full``) and recorder K
(``record -o killed``) start, then the rig, in real time until every process has discovered
every other, then at 20 times real time. An rclpy node in the test process follows its time and
changes re_f 10 -> 1e4 -> 300 with parameter calls; K is killed with SIGKILL half way, A is
stopped with SIGTERM at the end. All processes have exited when :func:`record_live_run` returns.
"""
import signal
import time

from helpers.processes import (
    ProcessGroup,
    child_env,
    next_domain_id,
    venv_bin,
    with_process_tails,
)
from helpers.sim_driver import DRIVER_ERRORS, Driver

RTF = 20.0
SCHEDULE = [(10.0, 0.0), (1e4, 15.0), (300.0, 75.0)]    # (re_f, from t' = sim seconds)
END = 105.0
KILL_AT = 45.0
FAST_TOPICS = ('/odom', '/wrench/lift', '/wrench/drag', '/wrench/aero', '/clock')


def record_live_run(root):
    """Run the rig and the recorders in ``root`` (a pathlib.Path); returns paths and outputs."""
    domain = next_domain_id()
    env = child_env(domain)
    group = ProcessGroup(env, cwd=root)
    start, started = group.start, group.started
    driver = Driver(domain)
    try:
        recorder = start([venv_bin('record'), '-o', 'full'])
        killed = start([venv_bin('record'), '-o', 'killed'])
        for process in (recorder, killed):
            process.wait_for('recording to')
        # Real time until everyone has discovered everyone (that takes a second or two),
        # then 20 times faster: a live change that does not start a new segment.
        sim = start([venv_bin('sim'), '--ros-args', '-p', 'real_time_factor:=1.0',
                     '-p', f're_f:={SCHEDULE[0][0]}', '-p', 'dt:=0.002',
                     '-p', 'diagnostics_rate_hz:=20.0'])
        for process in (recorder, killed):
            process.wait_for(r'subscribed to /odom')
            process.wait_for(r'subscribed to /rig/parameters')
        driver.connect()
        driver.wait_sim_time(0.0)
        driver.set_parameter('real_time_factor', RTF)
        kill_ns = None
        for re_f, at in SCHEDULE[1:]:
            if kill_ns is None and at > KILL_AT:
                driver.wait_sim_time(KILL_AT)
                killed.signal(signal.SIGKILL)
                kill_ns = time.time_ns()
            driver.wait_sim_time(at)
            driver.set_parameter('re_f', re_f)
        driver.wait_sim_time(END)
        recorder.signal(signal.SIGTERM)
        assert recorder.wait(30) == 0, recorder.output
        sim.signal(signal.SIGINT)
        sim.wait(30)
        killed.wait(10)
        return {'root': root, 'full': root / 'full', 'killed': root / 'killed',
                'kill_ns': kill_ns, 'recorder': recorder.output, 'sim': sim.output}
    except DRIVER_ERRORS as error:
        raise with_process_tails(error, started) from None
    finally:
        driver.close()
        group.kill_all()
