"""The ``strouhal`` channel of the Foxglove view: the running St next to the model's St.

The rig reports the running St (St = 2A / U', U' the last stroke-averaged speed) in its
diagnostics (key ``strouhal``, as text); the model's St for the rig's parameters is not
published by the rig. This channel carries both as numbers (JSON) so one plot shows the running
value against the model's as a reference line: the model's St is the terminal state reached
from the rig's ``initial_speed`` (:func:`flapping_ros.model.return_map.terminal_state`, the
half-stroke return map), computed from the parameters the rig reports on ``rig/parameters``
whenever they change. ``null`` where there is no finite value (first stroke; the plate ends
stationary: St is infinite; the model's state is undetermined).
"""
import json
import math

from flapping_ros.live_view.parameter_values import finite_or_none

#: The channel's name relative to the rig's namespace.
TOPIC = 'strouhal'
SCHEMA_NAME = 'flapping_ros.Strouhal'
#: JSON Schema of the messages (what the apps use to list the fields).
SCHEMA = {
    'type': 'object',
    'title': SCHEMA_NAME,
    'properties': {
        'stamp': {'type': 'object', 'description': 'simulation time of the diagnostics',
                  'properties': {'sec': {'type': 'integer'}, 'nsec': {'type': 'integer'}}},
        'running': {'type': ['number', 'null'],
                    'description': "running St = 2A/U' of the last stroke (rig diagnostics)"},
        'model': {'type': ['number', 'null'],
                  'description': "the model's terminal St for the rig's parameters"},
        'model_state': {'type': 'string',
                        'description': 'flight, stationary, undetermined, or unknown'},
    },
}
SCHEMA_BYTES = json.dumps(SCHEMA).encode()
#: Rig parameters the model's St depends on (plus the nine aerodynamic constants).
MODEL_INPUTS = ('mass', 'amplitude', 're_f', 'initial_speed')


def model_strouhal(values):
    """``(St or None, state)`` of the model for a rig parameter mapping ``values``.

    ``values``: the rig's parameters by name (the complete set of ``rig/parameters``). The
    state is 'flight' (St finite), 'stationary' (St infinite: None), 'undetermined' (the model
    cannot say: None) or 'unknown' (the parameters are incomplete or invalid: None).
    """
    from flapping_ros.model.return_map import terminal_state
    from flapping_ros.rig.settings import SimSettings
    from flapping_ros.util.errors import FlappingInputError

    try:
        known = {k: v for k, v in values.items() if k in SimSettings().as_dict()}
        settings = SimSettings.from_mapping(known)
        state = terminal_state(settings.mass, settings.amplitude, settings.re_f,
                               constants=settings.constants, v0=settings.initial_speed)
    except (FlappingInputError, KeyError, TypeError, ValueError):
        return None, 'unknown'
    if state.undetermined is not None:
        return None, 'undetermined'
    if math.isinf(state.strouhal):
        return None, 'stationary'
    return finite_or_none(state.strouhal), 'flight'


def running_strouhal(statuses, hardware_id):
    """The running St in a DiagnosticArray's statuses of the rig ``hardware_id`` (or None).

    ``statuses``: ``(hardware_id, {key: value text})`` pairs. Statuses of other rigs are
    ignored (contract: a status belongs to a rig by hardware_id, never by topic).
    """
    for status_id, values in statuses:
        if status_id == hardware_id and 'strouhal' in values:
            return finite_or_none(values['strouhal'])
    return None


def message(stamp_ns, running, model, model_state):
    """One message of the channel (JSON bytes)."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return json.dumps({'stamp': {'sec': sec, 'nsec': nsec}, 'running': running,
                       'model': model, 'model_state': model_state}).encode()
