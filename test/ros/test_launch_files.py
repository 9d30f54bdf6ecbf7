"""The launch files: both declare the same arguments; the Python one builds the rig and a
conditional recorder with launch / launch_ros (Jazzy) where those are importable.

``launch`` and ``launch_ros`` are not on PyPI, so in the project's venv the tests that need
them are reported as SKIPPED with that reason; on a ROS install (or a venv with upstream
launch) they run.
"""
import importlib.util
import os
import xml.etree.ElementTree as ElementTree

import pytest
from helpers.processes import REPO

LAUNCH_PY = os.path.join(REPO, 'launch', 'rig.launch.py')
LAUNCH_XML = os.path.join(REPO, 'launch', 'rig.launch.xml')
ARGUMENTS = {'namespace', 'params_file', 're_f', 'amplitude', 'mass', 'record', 'bag',
             'foxglove', 'foxglove_port', 'use_sim_time'}
NO_LAUNCH = ('launch / launch_ros (ROS 2 Jazzy) are not importable here: they are not on PyPI; '
             'this runs on a ROS install or a venv with upstream launch')


def _xml_arguments():
    root = ElementTree.parse(LAUNCH_XML).getroot()
    assert root.tag == 'launch'
    declared = {arg.get('name'): arg.get('default') for arg in root.findall('arg')}
    include = root.findall('include')
    return declared, include


def test_xml_declares_the_same_arguments_and_includes_the_python_file():
    declared, include = _xml_arguments()
    assert set(declared) == ARGUMENTS
    assert declared['params_file'] == '$(find-pkg-share flapping_ros)/config/sim.yaml'
    assert (declared['record'], declared['use_sim_time']) == ('false', 'false')
    assert (declared['foxglove'], declared['foxglove_port']) == ('false', '8765')
    assert len(include) == 1
    assert include[0].get('file') == '$(find-pkg-share flapping_ros)/launch/rig.launch.py'
    assert {a.get('name'): a.get('value') for a in include[0].findall('arg')} == {
        name: f'$(var {name})' for name in ARGUMENTS}


def _description(request, monkeypatch):
    """The installed rig.launch.py's description, with the colcon build's share directory
    first on AMENT_PREFIX_PATH (get_package_share_directory finds the installed config)."""
    pytest.importorskip('launch', reason=NO_LAUNCH)
    pytest.importorskip('launch_ros', reason=NO_LAUNCH)
    prefix = request.getfixturevalue('colcon_install')
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(
        p for p in (str(prefix), os.environ.get('AMENT_PREFIX_PATH')) if p))
    installed = prefix / 'share' / 'flapping_ros' / 'launch' / 'rig.launch.py'
    assert installed.read_text() == open(LAUNCH_PY).read()
    spec = importlib.util.spec_from_file_location('rig_launch', installed)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def _nodes(description, **given):
    """Run the description's OpaqueFunction with ``given`` launch arguments: the Nodes."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    from launch import LaunchContext

    context = LaunchContext()
    for action in description.entities:
        if isinstance(action, DeclareLaunchArgument):
            context.launch_configurations[action.name] = given.get(
                action.name, ''.join(s.perform(context) for s in action.default_value))
    opaque = [a for a in description.entities if isinstance(a, OpaqueFunction)]
    assert len(opaque) == 1
    return context, opaque[0].execute(context)


def _parameters(context, node):
    from launch_ros.utilities import evaluate_parameters
    return evaluate_parameters(context, node._Node__parameters)


@pytest.mark.ros
@pytest.mark.slow
def test_python_file_declares_exactly_the_arguments(request, monkeypatch):
    description = _description(request, monkeypatch)
    assert {a.name for a in description.get_launch_arguments()} == ARGUMENTS
    context, nodes = _nodes(description)
    sim, recorder, bridge = nodes
    assert (sim.node_package, sim.node_executable) == ('flapping_ros', 'sim')
    assert (recorder.node_package, recorder.node_executable) == ('flapping_ros', 'record')
    assert (bridge.node_package, bridge.node_executable) == ('flapping_ros', 'foxglove')
    # Defaults: the installed config/sim.yaml, no overrides, use_sim_time false, no recorder.
    files, values = _parameters(context, sim)
    assert str(files) == str(request.getfixturevalue('colcon_install') / 'share'
                             / 'flapping_ros' / 'config' / 'sim.yaml')
    assert values == {'use_sim_time': False}
    assert recorder.condition.evaluate(context) is False
    assert bridge.condition.evaluate(context) is False
    assert bridge._Node__arguments == ['--port', '8765']


@pytest.mark.ros
@pytest.mark.slow
def test_python_file_passes_overrides_namespace_and_the_recorder(request, monkeypatch):
    description = _description(request, monkeypatch)
    context, (sim, recorder, bridge) = _nodes(
        description, namespace='rig2', re_f='1e4', mass='2', record='true', bag='/tmp/x_bag',
        use_sim_time='true', foxglove='true', foxglove_port='9001')
    assert _parameters(context, sim)[1] == {'re_f': 1e4, 'mass': 2.0, 'use_sim_time': True}
    assert sim._Node__node_namespace == recorder._Node__node_namespace == 'rig2'
    assert bridge._Node__node_namespace == 'rig2'
    assert bridge.condition.evaluate(context) is True
    assert bridge._Node__arguments == ['--port', '9001']
    assert list(_parameters(context, bridge)) == [{'use_sim_time': True}]
    assert recorder.condition.evaluate(context) is True
    assert recorder._Node__arguments == ['-o', '/tmp/x_bag']
    assert list(_parameters(context, recorder)) == [{'use_sim_time': True}]
    _, (_, default_bag, _) = _nodes(description, record='true')
    assert default_bag._Node__arguments == []          # record's own timestamped name
    with pytest.raises(RuntimeError, match='re_f'):
        _nodes(description, re_f='fast')
    with pytest.raises(RuntimeError, match='foxglove_port'):
        _nodes(description, foxglove_port='http')
