"""The shipped Foxglove / Lichtblick layout (config/foxglove_layout.json): its structure.

What can be checked without the apps: the layout file's shape (configById + a mosaic tree whose
leaves are exactly the configured panels), panel types the apps have, the Plot panel's config
keys and enumerations (Lichtblick's PlotConfig), and that every message path names a topic the
bridge advertises and fields its message type has (rclpy message classes / the strouhal JSON
schema, independent of the layout). Whether the apps render it as intended needs the apps.
"""
import importlib
import json
import os
import re

from helpers.processes import REPO

from flapping_ros.live_view import strouhal_channel
from flapping_ros.live_view.channels import BRIDGED_TOPICS, resolve

LAYOUT = os.path.join(REPO, 'config', 'foxglove_layout.json')
PANEL_TYPES = {'Plot', '3D', 'DiagnosticSummary', 'DiagnosticStatusPanel', 'Parameters'}
PLOT_KEYS = {'paths', 'showLegend', 'legendDisplay', 'showPlotValuesInLegend', 'showXAxisLabels',
             'showYAxisLabels', 'isSynced', 'xAxisVal', 'sidebarDimension'}


def _leaves(node):
    if isinstance(node, str):
        return [node]
    assert set(node) <= {'direction', 'first', 'second', 'splitPercentage'}, node
    assert node['direction'] in ('row', 'column')
    assert 0 < node.get('splitPercentage', 50) < 100
    return _leaves(node['first']) + _leaves(node['second'])


def _message_class(type_name):
    package, _, short = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), short)


def _check_fields(message, fields, path):
    """Walk ``fields`` (``a.b[:]{k=="v"}.c``) through a message instance of the type."""
    for part in fields:
        match = re.fullmatch(r'(\w+)(\[:\])?(\{(\w+)==".*"\})?', part)
        assert match, f'{path}: cannot read {part!r}'
        name, sequence, _, filter_field = match.groups()
        assert hasattr(message, name), f'{path}: {type(message).__name__} has no {name}'
        value = getattr(message, name)
        if sequence:
            # one element of the sequence's type, from the field's declared type
            element_type = type(message).SLOT_TYPES[list(type(message).get_fields_and_field_types())
                                                     .index(name)].value_type
            module = importlib.import_module('.'.join(element_type.namespaces))
            value = getattr(module, element_type.name)()
            if filter_field:
                assert hasattr(value, filter_field), f'{path}: no {filter_field}'
        message = value


def test_layout_is_a_complete_mosaic_of_known_panels():
    with open(LAYOUT, encoding='utf-8') as stream:
        layout = json.load(stream)
    assert {'configById', 'layout'} <= set(layout)
    leaves = _leaves(layout['layout'])
    assert sorted(leaves) == sorted(layout['configById'])
    types = {panel_id.split('!')[0] for panel_id in leaves}
    assert types == PANEL_TYPES
    assert layout['configById']['3D!scene']['topics']['/markers']['visible'] is True
    assert layout['configById']['3D!scene']['followTf'] == 'odom'
    assert layout['configById']['DiagnosticSummary!summary']['topicToRender'] == '/diagnostics'
    for config in layout['configById'].values():   # the title key of each app
        assert config['foxglovePanelTitle'] == config['lichtblickPanelTitle']


def test_every_plot_path_names_an_advertised_topic_and_existing_fields():
    with open(LAYOUT, encoding='utf-8') as stream:
        layout = json.load(stream)
    topics = {resolve('', t.name): t.type for t in BRIDGED_TOPICS}
    strouhal = resolve('', strouhal_channel.TOPIC)
    plotted = set()
    for panel_id, config in layout['configById'].items():
        if not panel_id.startswith('Plot!'):
            continue
        assert PLOT_KEYS <= set(config), PLOT_KEYS - set(config)
        assert config['legendDisplay'] in ('floating', 'top', 'left', 'none')
        assert config['xAxisVal'] == 'timestamp'
        for series in config['paths']:
            assert series['timestampMethod'] in ('receiveTime', 'headerStamp')
            assert series['enabled'] is True
            topic, _, rest = series['value'].partition('.')
            fields = re.findall(r'\w+(?:\[:\])?(?:\{\w+==".*?"\})?', rest)
            plotted.add(topic)
            if topic == strouhal:
                assert fields[0] in strouhal_channel.SCHEMA['properties']
                continue
            assert topic in topics, f'{series["value"]}: {topic} is not bridged'
            _check_fields(_message_class(topics[topic])(), fields, series['value'])
    assert {'/odom', '/wrench/lift', '/wrench/drag', strouhal} <= plotted
