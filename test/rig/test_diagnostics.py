"""What the rig reports in its diagnostics (ROS-free): name and hardware_id, level, message.

The expected texts are written out here from the contract (docs/live-rig.md), not taken from a
run of the code.
"""
import dataclasses
import math

from flapping_ros.rig.diagnostics import (
    OK,
    WARN,
    KeepingUpWindow,
    RigReport,
    rig_of_status,
    rig_status,
)
from flapping_ros.rig.engine import LiveRig
from flapping_ros.rig.settings import SimSettings


def _report(**changes):
    settings = SimSettings(amplitude=0.5)
    rig = LiveRig(settings)
    rig.advance(1500)
    sample = rig.sample()
    alpha, reynolds = rig.flow_state(sample)
    base = RigReport(
        settings=settings, sample=sample, attack_angle=alpha, reynolds=reynolds,
        stroke_count=1, mean_speed=0.25, strouhal=4.0, achieved_real_time_factor=1.0,
        achieved_publish_rate_hz=1000.0, max_tick_delay=0.001, mean_tick_time=1e-4,
        keeping_up=True, lag=0.0, max_lag=0.002, window_dropped_sim_time=0.0,
        dropped_sim_time=0.0, catch_up_limit=1.0, missing_stamps=0, last_gap=None,
        paused=False, amplitude_pending=None, reset_pending=False, resets=0,
        anchor_sim_time=0.0, anchor_wall_time=1.7e9, started_at=1.7e9, conflict=None)
    return dataclasses.replace(base, **changes)


def test_name_and_hardware_id_follow_the_node_full_name():
    status = rig_status('/rig2/flapping_sim', _report())
    assert (status.name, status.hardware_id) == ('/rig2/flapping_sim: rig', '/rig2/flapping_sim')
    assert rig_of_status(status.name, status.hardware_id) == '/rig2/flapping_sim'
    assert rig_of_status('/rig2/flapping_sim: motor', '/rig2/flapping_sim') is None
    assert rig_of_status('/old: rig', '') == '/old'     # a status without hardware_id


def test_levels_and_messages():
    moving = rig_status('/flapping_sim', _report())
    assert (moving.level, moving.message) == (OK, 'moving, St 4')
    assert rig_status('/s', _report(mean_speed=math.nan)).message == 'first stroke'
    assert rig_status('/s', _report(mean_speed=1e-4)).message == "stationary (U' = 0.0001)"
    assert rig_status('/s', _report(paused=True)).message == 'paused'
    behind = rig_status('/s', _report(keeping_up=False, achieved_real_time_factor=0.5,
                                      window_dropped_sim_time=0.25, missing_stamps=3))
    assert behind.level == WARN
    assert behind.message == ('not keeping up: real_time_factor 1 requested, 0.5 achieved; '
                              '0.25 s of simulation time dropped (backlog beyond catch_up_limit '
                              '1 s); 3 stamps missing since start')
    twin = rig_status('/s', _report(conflict='/odom already has a publisher (node /x)'))
    assert (twin.level, twin.message) == (WARN, '/odom already has a publisher (node /x); '
                                                'moving, St 4')


def test_values_are_text_in_the_documented_form():
    report = _report(last_gap=(None, 130_000_000), amplitude_pending=0.75)
    values = dict(rig_status('/s', report).values)
    assert values['keeping_up'] == 'true' and values['paused'] == 'false'
    assert values['amplitude'] == '0.5' and values['noise_seed'] == '0'
    assert values['last_gap_from'] == 'none' and values['last_gap_to'] == repr(0.13)
    assert values['amplitude_pending'] == '0.75'
    assert float(values['sim_time']) == report.sample.stamp_ns * 1e-9 == 1.5
    assert float(values['stroke_averaged_speed_m_s']) == 0.25 * 0.05 * 1.0   # U' l f
    assert float(values['attack_angle_deg']) == math.degrees(report.attack_angle)


def test_keeping_up_window():
    window = KeepingUpWindow(10.0, 100)
    assert math.isnan(window.publish_rate(10.0))
    window.published = 50
    assert window.publish_rate(10.5) == 100.0
    assert window.real_time_factor(10.5, 600, 1000.0) == 1.0
    assert window.keeping_up(0.05, 0.001) and not window.keeping_up(0.06, 0.001)
    assert window.keeping_up(0.06, 0.02)          # 5 periods of 20 ms
    window.skipped = 1
    assert not window.keeping_up(0.0, 0.001) and not window.keeping_up(0.0, 0.001, paused=True)
