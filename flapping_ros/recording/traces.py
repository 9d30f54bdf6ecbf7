"""The rigs in a bag, decoded into one RunTrace per run (no ROS import).

Reads each rig's ``odom`` (motion), ``rig/parameters`` (the complete parameter set, stamped with
the simulation time it took effect) and its diagnostics (the rig's own count of skipped publish
stamps, ``missing_stamps``), keeps who published each message (``publisher_gid`` when the
recorder stored it, the ``node`` field of the events) and when it arrived (log time), and
splits them into runs (see :mod:`flapping_ros.recording.runs`).

Diagnostics: every rig publishes on the absolute ``/diagnostics``, and a status belongs to the
rig whose node full name is its ``hardware_id`` (the ``node`` of that rig's rig/parameters
events). Bags recorded before that change hold each rig's diagnostics on ``<namespace>/
diagnostics``; a status whose hardware_id names no rig's node goes by that topic's namespace.
"""
import dataclasses

import numpy as np

from flapping_ros.model.constants import CONSTANT_SPECS, AeroConstants
from flapping_ros.model.scaling import RigDimensions
from flapping_ros.recording.runs import NodeNotInRig, build_runs
from flapping_ros.rig.diagnostics import rig_of_status
from flapping_ros.util.errors import FlappingInputError

ODOM_TYPE = 'nav_msgs/msg/Odometry'
PARAMETERS_TYPE = 'rcl_interfaces/msg/ParameterEvent'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
ODOM_SUFFIX = 'odom'
PARAMETERS_SUFFIX = 'rig/parameters'
DIAGNOSTICS_SUFFIX = 'diagnostics'
#: The rig's diagnostics keys read here (contract with the sim; absent in older bags).
DIAGNOSTICS_KEYS = ('missing_stamps', 'last_gap_from', 'last_gap_to', 'catch_up_limit')


@dataclasses.dataclass(frozen=True)
class ParameterSet:
    """The rig's effective parameters from one rig/parameters event (or one merged call)."""

    stamp: float          # simulation time [s] at which they took effect
    values: dict          # every parameter in force, name -> value
    changed: tuple = ()   # names this event carried (all of them for a complete set)

    def physics_key(self):
        from flapping_ros.recording.segments import PHYSICS_PARAMETERS
        return tuple(self.values.get(name) for name in PHYSICS_PARAMETERS)

    @property
    def re_f(self):
        return float(self.values['re_f'])

    @property
    def amplitude(self):
        return float(self.values['amplitude'])

    @property
    def mass(self):
        return float(self.values['mass'])

    def rig(self):
        """The RigDimensions (chord, span, frequency, density) in force."""
        keys = ('chord', 'span', 'frequency', 'density')
        return RigDimensions(**{k: float(self.values[k]) for k in keys if k in self.values})

    def constants(self):
        """The nine aerodynamic constants in force (paper defaults for any not recorded)."""
        return AeroConstants.from_mapping(
            {k: float(self.values[k]) for k in CONSTANT_SPECS if k in self.values},
            source='rig/parameters')


@dataclasses.dataclass
class RunTrace:
    """One run of one rig: motion and parameter history (SI units, simulation time)."""

    namespace: str
    time: np.ndarray      # [s]
    x: np.ndarray         # forward position [m]
    z: np.ndarray         # heave position [m]
    vx: np.ndarray        # [m/s]
    vz: np.ndarray        # [m/s]
    parameters: list      # ParameterSet, by stamp
    run: int = 1          # run number within the namespace
    node: str | None = None
    publisher_gid: str | None = None
    first_wall_ns: int | None = None   # log time of the first sample [ns since the epoch]
    cause: str = 'first'               # what began the run: 'first', 'restart', 'new publisher'
    diagnostics: list = dataclasses.field(default_factory=list)  # (stamp [s], values)
    notes: list = dataclasses.field(default_factory=list)

    @property
    def label(self):
        """'run N (node, first sample at wall time)' for tables and notes."""
        import datetime
        wall = '' if self.first_wall_ns is None else ', ' + datetime.datetime.fromtimestamp(
            self.first_wall_ns * 1e-9, datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')
        return f'run {self.run} ({self.node or "unknown node"}{wall})'


def _parameter_value(item):
    """The Python value of a decoded rcl_interfaces/Parameter (flat dict)."""
    kind = item.get('value.type', 0)
    field = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
             5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
             8: 'double_array_value', 9: 'string_array_value'}.get(kind)
    return None if field is None else item.get('value.' + field)


def _stamp(message, prefix):
    return message[prefix + '.sec'] + message[prefix + '.nanosec'] * 1e-9


def _namespace(name, suffix):
    return name[:-len(suffix)].rstrip('/') or '/'


def find_rigs(bag):
    """Namespaces of the rigs in a bag: {namespace: (odom topic, parameters topic)}."""
    odoms = {_namespace(t.name, ODOM_SUFFIX): t.name for t in bag.topics.values()
             if t.type == ODOM_TYPE and t.name.endswith('/' + ODOM_SUFFIX)}
    params = {_namespace(t.name, PARAMETERS_SUFFIX): t.name for t in bag.topics.values()
              if t.type == PARAMETERS_TYPE and t.name.endswith('/' + PARAMETERS_SUFFIX)}
    where = bag.mcap_path
    if not odoms:
        listed = ', '.join(f'{t.name} [{t.type}]' for t in bag.topics.values()) or 'none'
        raise FlappingInputError(
            f'{where}: no rig topics (no {ODOM_TYPE} "odom" topic; topics: {listed}); record '
            'the rig with `flapping-ros record`')
    rigs = {ns: (odom, params[ns]) for ns, odom in odoms.items() if ns in params}
    if not rigs:
        raise FlappingInputError(
            f'{where}: has {", ".join(odoms.values())} but no rig/parameters topic, so M, A '
            'and Re_f are unknown; record with the default topics of `flapping-ros record`')
    return rigs


def _diagnostics_topics(bag):
    """The decodable DiagnosticArray topics: {topic: the namespace its name implies}."""
    return {t.name: _namespace(t.name, DIAGNOSTICS_SUFFIX) for t in bag.topics.values()
            if t.type == DIAGNOSTICS_TYPE and t.definition
            and (t.name == '/' + DIAGNOSTICS_SUFFIX or t.name.endswith('/' + DIAGNOSTICS_SUFFIX))}


def _rig_statuses(decoded):
    """[(node full name, {key: value})] of the rig statuses in a DiagnosticArray."""
    found = []
    for status in decoded['status']:
        node = rig_of_status(status['name'], status['hardware_id'])
        if node is not None:
            found.append((node, {kv['key']: kv['value'] for kv in status['values']
                                 if kv['key'] in DIAGNOSTICS_KEYS}))
    return found


def _rig_of_diagnostics(node, topic_namespace, rig_nodes):
    """The namespace of the rig a status belongs to: the rig whose rig/parameters node is the
    status's hardware_id; else, on ``<ns>/diagnostics`` (a bag from before /diagnostics), the
    rig of that namespace; or None (another node's status on /diagnostics)."""
    owners = [ns for ns, nodes in rig_nodes.items() if node in nodes]
    if owners:
        return topic_namespace if topic_namespace in owners else owners[0]
    if topic_namespace != '/' and topic_namespace in rig_nodes:   # <ns>/diagnostics: old bag
        return topic_namespace
    return None


def _decoder_for(bag, topic):
    from flapping_ros.bag.cdr import compile_decoder
    info = bag.topics[topic]
    if not info.definition:
        raise FlappingInputError(f'{bag.mcap_path}: topic {topic} has no message '
                                 'definition in the bag; it cannot be decoded')
    return compile_decoder(info.type, info.definition)


def parameter_sets(events):
    """ParameterSets from merged (stamp, values) events: each holds every value in force."""
    sets, merged = [], {}
    for stamp, values in events:
        merged = {**merged, **values}
        sets.append(ParameterSet(stamp, dict(merged), tuple(values)))
    return sets


def read_run_traces(bag, progress=None, node=None):
    """Decode the odom, rig/parameters and diagnostics of every rig into RunTraces (per run)."""
    rigs = find_rigs(bag)
    decoders, wanted = {}, {}
    for namespace, (odom, params) in rigs.items():
        for topic in (odom, params):
            decoders[topic] = _decoder_for(bag, topic)
        wanted[odom] = ('odom', namespace)
        wanted[params] = ('params', namespace)
    for topic, namespace in _diagnostics_topics(bag).items():
        decoders[topic] = _decoder_for(bag, topic)
        wanted[topic] = ('diagnostics', namespace)
    samples = {ns: {} for ns in rigs}
    events = {ns: [] for ns in rigs}
    statuses = []   # (topic namespace, log time [s], stamp [s], values, node)
    total = sum(bag.topics[t].message_count for t in wanted) or 1
    done = 0
    for message in bag.messages(list(wanted), in_log_time_order=True):
        kind, namespace = wanted[message.topic]
        gid = getattr(message, 'publisher_gid', None)
        try:
            decoded = decoders[message.topic](message.data)
        except ValueError as error:
            raise FlappingInputError(
                f'{bag.mcap_path}: a {message.topic} message does not match its schema '
                f'({error}); the bag is damaged') from None
        if kind == 'odom':
            samples[namespace].setdefault(gid, []).append((
                _stamp(decoded, 'header.stamp'), decoded['pose.pose.position.x'],
                decoded['pose.pose.position.z'], decoded['twist.twist.linear.x'],
                decoded['twist.twist.linear.z'], message.log_time))
        elif kind == 'params':
            values = {}
            for item in decoded['new_parameters'] + decoded['changed_parameters']:
                values[item['name']] = _parameter_value(item)
            events[namespace].append((message.log_time * 1e-9, _stamp(decoded, 'stamp'),
                                      values, decoded['node'], gid))
        else:
            for status_node, values in _rig_statuses(decoded):
                if values:
                    statuses.append((namespace, message.log_time * 1e-9,
                                     _stamp(decoded, 'header.stamp'), values, status_node))
        done += 1
        if progress is not None and done % 20000 == 0:
            progress(f'decoded {done} of {total} rig messages')
    rig_nodes = {ns: {e[3] for e in found} for ns, found in events.items()}
    diagnostics = {ns: [] for ns in rigs}
    for topic_namespace, log, stamp, values, status_node in statuses:
        owner = _rig_of_diagnostics(status_node, topic_namespace, rig_nodes)
        if owner is not None:
            diagnostics[owner].append((log, stamp, values, status_node))
    traces, absent = [], None
    for namespace, (odom, _) in rigs.items():
        rows = {gid: np.array(found, dtype=float).reshape(-1, 6)
                for gid, found in samples[namespace].items()}
        try:
            runs = build_runs(namespace, odom, rows, events[namespace],
                              diagnostics[namespace], node)
        except NodeNotInRig as error:   # --node: another rig of the bag may be the one
            absent = error
            continue
        if not runs:
            traces.append(RunTrace(namespace, *np.empty((5, 0)),
                                   parameter_sets(_all_events(events[namespace], node))))
            continue
        for run in runs:
            data = run.rows[np.argsort(run.rows[:, 0], kind='stable')]
            traces.append(RunTrace(namespace, *data[:, :5].T, parameter_sets(run.events),
                                   run.number, run.node, run.publisher_gid, run.first_wall_ns,
                                   run.cause, run.diagnostics, run.notes))
    if not traces and absent is not None:
        raise FlappingInputError(str(absent))
    return traces


def _all_events(events, node):
    from flapping_ros.recording.runs import merge_same_stamp
    return merge_same_stamp([(s, v) for (_, s, v, n, _) in events if node is None or n == node])


__all__ = ['DIAGNOSTICS_KEYS', 'ParameterSet', 'RunTrace', 'find_rigs', 'parameter_sets',
           'read_run_traces']
