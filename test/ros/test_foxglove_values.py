"""The Foxglove view's ROS-free pieces: parameter values, the strouhal channel, .srv halves.

The model's St on the strouhal channel is checked against brute-force integration of eq. 2.3
(``run_until_settled``: solve_ivp, LSODA, stroke after stroke until settled), independent of
the return map the channel uses.
"""
import json

import foxglove
import pytest
from foxglove import ParameterType

from flapping_ros.live_view import strouhal_channel as sc
from flapping_ros.live_view.channels import resolve, split_service_definition
from flapping_ros.live_view.parameter_values import decoded_value, from_foxglove, to_foxglove
from flapping_ros.model.integrate import run_until_settled
from flapping_ros.rig.settings import SimSettings


@pytest.mark.parametrize('kind, value', [('double', 2.0), ('double', 1e-9), ('integer', 7),
                                         ('bool', True), ('string', 'rig2/'),
                                         ('double_array', [1.0, 2.5]),
                                         ('string_array', ['a', 'b']),
                                         ('integer_array', [1, 2])])
def test_parameter_values_survive_the_round_trip(kind, value):
    assert from_foxglove(to_foxglove('p', kind, value)) == (kind, value)


def test_a_whole_valued_double_stays_a_double():
    parameter = foxglove.Parameter('re_f', value=100, type=ParameterType.Float64)
    assert from_foxglove(parameter) == ('double', 100.0)
    assert to_foxglove('re_f', 'double', 100.0).type == ParameterType.Float64


@pytest.mark.parametrize('value, reason', [({'a': 1}, 'cannot be a ROS parameter'),
                                           ([1, 'x'], 'of one type'), (None, 'no value')])
def test_values_ros_cannot_hold_are_refused_with_a_reason(value, reason):
    with pytest.raises(ValueError, match=reason):
        from_foxglove(foxglove.Parameter('p', value=value))


def test_what_the_sdk_types_itself_passes_as_that_type():
    # The SDK gives an empty array the Float64Array hint and an integer beyond 64 bits a
    # float: both reach the rig as doubles (which refuses them if the parameter is not one).
    assert from_foxglove(foxglove.Parameter('p', value=[])) == ('double_array', [])
    assert from_foxglove(foxglove.Parameter('p', value=2 ** 70)) == ('double', float(2 ** 70))


def test_decoded_parameter_values_by_type_id():
    fields = {'value.type': 3, 'value.double_value': 2.5, 'value.integer_value': 0}
    assert decoded_value(fields) == ('double', 2.5)
    assert decoded_value({'value.type': 9, 'value.string_array_value': ('a',)}) == \
        ('string_array', ['a'])
    assert decoded_value({'value.type': 42}) == ('not_set', None)


def test_running_strouhal_belongs_to_the_rig_by_hardware_id():
    statuses = [('/rig2/flapping_sim', {'strouhal': '0.3'}),
                ('/flapping_sim', {'strouhal': '0.19'}), ('/flapping_sim', {'other': '1'})]
    assert sc.running_strouhal(statuses, '/flapping_sim') == 0.19
    assert sc.running_strouhal(statuses, '/rig3/flapping_sim') is None
    assert sc.running_strouhal([('/flapping_sim', {'strouhal': 'nan'})], '/flapping_sim') is None
    assert sc.running_strouhal([('/flapping_sim', {'strouhal': 'inf'})], '/flapping_sim') is None


def test_model_strouhal_matches_brute_force_integration():
    values = SimSettings().as_dict()
    values.update(re_f=300.0, initial_speed=0.01)
    model, state = sc.model_strouhal(values)
    brute = run_until_settled(1.0, 1.0, 300.0, v0=0.01)
    assert state == 'flight' and brute.state == 'flight'
    assert model == pytest.approx(brute.strouhal, rel=1e-6)
    values['re_f'] = 10.0                         # below Re_f* = 25: the plate stays put
    assert sc.model_strouhal(values) == (None, 'stationary')
    assert sc.model_strouhal({'re_f': -1.0}) == (None, 'unknown')


def test_strouhal_message_is_json_with_nulls_for_non_finite():
    text = sc.message(1_500_000_000, None, 0.2, 'flight')
    assert json.loads(text) == {'stamp': {'sec': 1, 'nsec': 500_000_000}, 'running': None,
                                'model': 0.2, 'model_state': 'flight'}
    assert set(json.loads(text)) == set(sc.SCHEMA['properties'])
    assert json.loads(sc.SCHEMA_BYTES) == sc.SCHEMA


def test_names_and_service_halves():
    assert resolve('/rig2', 'odom') == '/rig2/odom'
    assert resolve('/', 'odom') == '/odom'
    assert resolve('/rig2', '/diagnostics') == '/diagnostics'
    assert split_service_definition('---\nbool success\nstring message\n') == \
        ('', 'bool success\nstring message\n')
    assert split_service_definition('bool data\n---\nbool success\n') == \
        ('bool data\n', 'bool success\n')
