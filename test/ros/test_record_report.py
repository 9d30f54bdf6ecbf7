"""The recorder's report of the rig's own skipped-stamp count, and refused -o values."""
import signal
import time

import pytest
from helpers.processes import venv_bin

pytestmark = pytest.mark.ros


def _exit_code(main, argv):
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


@pytest.mark.parametrize('output, words', [('', 'empty'), ('  ', 'empty'),
                                           ('missing/parent/bag', 'does not exist')])
def test_record_refuses_empty_or_parentless_output(tmp_path, capsys, monkeypatch, output, words):
    from flapping_ros.ros import record_node
    monkeypatch.chdir(tmp_path)
    assert _exit_code(record_node.main, ['-o', output]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert list(tmp_path.iterdir()) == []          # no default-named bag, no parents made


def test_report_gives_each_rigs_missing_stamps(launch, tmp_path, ros_domain):
    """Diagnostics as the rig publishes them (contract 1); a rig without the key (an older
    sim) gets no line."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.duration import Duration

    recorder = launch([venv_bin('record'), '-o', tmp_path / 'bag', '/diagnostics'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = rclpy.create_node('fake_rigs', context=context)
        publisher = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() < 1:
            assert time.monotonic() < deadline, recorder.output
            time.sleep(0.02)

        def status(node, part='rig', **values):
            return DiagnosticStatus(name=f'{node}: {part}', hardware_id=node, values=[
                KeyValue(key=k, value=str(v)) for k, v in values.items()])

        # Both rigs on the one /diagnostics: each is the rig of its hardware_id; a status of
        # another part of the same hardware (not ': rig') is not the rig's count.
        sent = [
            [status('/a/flapping_sim', missing_stamps=0, last_gap_from='none',
                    last_gap_to='none'), status('/old', keeping_up='true')],
            [status('/b/flapping_sim', missing_stamps=0, last_gap_from='none',
                    last_gap_to='none'),
             status('/a/flapping_sim', missing_stamps=37, last_gap_from=1.25,
                    last_gap_to=1.288)],
            [status('/b/flapping_sim', 'motor', missing_stamps=99)],
        ]
        for statuses in sent:
            publisher.publish(DiagnosticArray(status=statuses))
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        node.destroy_node()
    finally:
        context.try_shutdown()
    recorder.signal(signal.SIGINT)
    assert recorder.wait(60) == 0, recorder.output
    lines = [line.strip() for line in recorder.output.splitlines()
             if 'missing stamps (counted by the rig)' in line]
    assert lines == [
        '/a/flapping_sim: rig: missing stamps (counted by the rig): 37 '
        '(last gap after t = 1.25 s, up to t = 1.288 s)',
        '/b/flapping_sim: rig: missing stamps (counted by the rig): 0'], recorder.output


def test_default_topics_in_a_namespace_include_the_absolute_diagnostics(launch, tmp_path):
    """``record --ros-args -r __ns:=/rig1`` records that rig's topics, and the one /diagnostics
    (where every rig reports, told apart by hardware_id) and /clock (contract 1)."""
    recorder = launch([venv_bin('record'), '-o', tmp_path / 'ns', '--ros-args',
                       '-r', '__ns:=/rig1'])
    match = recorder.wait_for(r'recording to \S+ \((.*)\)$', 30)
    assert match.group(1).split(', ') == [
        '/rig1/odom', '/rig1/wrench/lift', '/rig1/wrench/drag', '/rig1/wrench/aero',
        '/diagnostics', '/rig1/rig/parameters', '/clock']
    recorder.signal(signal.SIGINT)
    assert recorder.wait(30) == 0, recorder.output
