"""A recording split into runs: one rig process, one publisher, one clock (no ROS import).

A run is what one start of the rig published, as far as it was recorded. A new run begins

* where the odom stamps go backwards (the simulation clock restarted: a new process);
* with a new odom publisher: its GID (``RawMessage.publisher_gid``, from recorders that keep
  one MCAP channel per publisher with ``publisher_gid`` channel metadata), or else the stream
  of stamps restarting;
* in rig/parameters, with a rig start event (stamp 0 after earlier events of the same node,
  well apart in wall time), stamps going backwards, or a new node name or publisher.

Parameter and diagnostics messages are matched to the odom run they belong to by publisher
(GUID prefix: publishers of one DDS participant share their first 12 bytes; see
:func:`participant`), by node name, and by the wall time (log time) at which they arrived.
Two publishers whose messages interleave on one rig's odom topic are refused with one line that
names the topic and the nodes; ``node=NAME`` keeps only that node's runs.
"""
import dataclasses

import numpy as np

from flapping_ros.util.errors import FlappingInputError


class NodeNotInRig(FlappingInputError):
    """``node`` names no node of this rig (another rig of the bag may have it)."""


#: A start event can arrive this long [s of wall time] before its run's first odom message.
START_SLACK_S = 2.0
#: Two events of one node at one stamp this far apart in wall time [s] are two rig starts.
RESTART_WALL_GAP_S = 0.2
#: Diagnostics this long [s of wall time] around a run's odom still belong to it.
DIAGNOSTICS_SLACK_S = 1.0


def participant(gid):
    """The DDS participant part of a publisher GID (first 12 of 16 bytes, lower-case hex).

    Publishers of one process share it (rmw_fastrtps: GID = GUID prefix + entity id), so it ties
    a node's odom publisher to its rig/parameters publisher. None without a GID.
    """
    return gid[:24].lower() if isinstance(gid, str) and len(gid) >= 24 else None


@dataclasses.dataclass
class OdomPiece:
    """Consecutive odom samples of one publisher with increasing stamps."""

    gid: str | None
    rows: np.ndarray          # (n, 6): stamp [s], x, z, vx, vz [SI], log time [ns]

    @property
    def first_log(self):
        return float(self.rows[0, 5]) * 1e-9

    @property
    def last_log(self):
        return float(self.rows[-1, 5]) * 1e-9


@dataclasses.dataclass
class EventRun:
    """Consecutive rig/parameters events of one rig start: (log time [s], stamp [s], values)."""

    node: str
    gid: str | None
    events: list

    @property
    def first_log(self):
        return self.events[0][0]


@dataclasses.dataclass
class Run:
    """One run of one rig: its samples, parameter events and diagnostics."""

    namespace: str
    number: int               # 1, 2, ... in order of the first sample (per namespace)
    node: str | None          # fully qualified node name from rig/parameters
    publisher_gid: str | None
    first_wall_ns: int        # log time of the first odom sample [ns since the epoch]
    cause: str                # 'first', 'restart' (clock went back) or 'new publisher'
    rows: np.ndarray          # as OdomPiece.rows, by stamp
    events: list              # (stamp [s], values) by stamp, same-stamp events merged
    diagnostics: list         # (stamp [s], {key: value}) of the rig's status, by stamp
    notes: list = dataclasses.field(default_factory=list)


def split_pieces(rows, gid):
    """OdomPieces of one publisher's rows (log-time order): cut where stamps go backwards."""
    if not len(rows):
        return []
    back = np.nonzero(np.diff(rows[:, 0]) < 0)[0] + 1
    pieces = []
    for part in np.split(rows, back):
        keep = np.concatenate([[True], np.diff(part[:, 0]) > 0])   # drop repeated stamps
        pieces.append(OdomPiece(gid, part[keep]))
    return pieces


def _continues(pieces):
    """(i, j) where piece j's stamps continue an earlier piece i across another one, or None.

    A restart starts again from a small stamp, below where every earlier piece ended; pieces
    of two interleaved publishers pick up where an earlier piece of the same one stopped.
    """
    lowest, where = None, None      # the lowest last stamp among pieces 0 .. j-2
    for j in range(2, len(pieces)):
        last = pieces[j - 2].rows[-1, 0]
        if lowest is None or last < lowest:
            lowest, where = last, j - 2
        if pieces[j].rows[0, 0] > lowest:
            return where, j
    return None


def split_event_runs(events):
    """EventRuns from (log time [s], stamp [s], values, node, gid) tuples.

    Events are grouped by publisher (GID, or node name without one) and cut where the stamp
    goes backwards or a start event (stamp 0) follows earlier events after a pause in wall time.
    """
    groups = {}
    for event in sorted(events, key=lambda e: e[0]):
        key = event[4] if event[4] else ('node', event[3])
        groups.setdefault(key, []).append(event)
    runs = []
    for group in groups.values():
        current = None
        for log, stamp, values, node, gid in group:
            if current is not None:
                last_log, last_stamp = current.events[-1][0], current.events[-1][1]
                restart = stamp < last_stamp or (
                    stamp == 0.0 and log - last_log > RESTART_WALL_GAP_S)
                if restart or node != current.node:
                    current = None
            if current is None:
                current = EventRun(node, gid, [])
                runs.append(current)
            current.events.append((log, stamp, values))
    return sorted(runs, key=lambda r: r.first_log)


def merge_same_stamp(events):
    """(stamp, values) by stamp, events at one stamp merged into one (one set_parameters call).

    ``values`` of each event are what it carried; later events at the same stamp override.
    """
    merged = []
    for stamp, values in sorted(events, key=lambda e: e[0]):
        if merged and merged[-1][0] == stamp:
            merged[-1] = (stamp, {**merged[-1][1], **values})
        else:
            merged.append((stamp, dict(values)))
    return merged


def _distance(log, first, last):
    """Wall-time distance [s] of ``log`` from the interval [first - START_SLACK_S, last]."""
    if first - START_SLACK_S <= log <= last:
        return 0.0
    return first - START_SLACK_S - log if log < first else log - last


def _nodes_of(event_runs, piece):
    """Node names whose parameter publisher shares the piece's DDS participant."""
    owner = participant(piece.gid)
    if owner is None:
        return set()
    return {r.node for r in event_runs if participant(r.gid) == owner}


def build_runs(namespace, odom_topic, odom_rows, events, diagnostics, node=None):
    """Split one rig's messages into Runs.

    Parameters
    ----------
    namespace, odom_topic : str
        The rig's namespace and odom topic (for messages).
    odom_rows : dict
        ``{gid or None: (n, 6) array}`` of stamp [s], x, z, vx, vz [SI], log time [ns], in log
        time order per publisher.
    events : list
        (log time [s], stamp [s], values, node, gid) of rig/parameters.
    diagnostics : list
        (log time [s], stamp [s], values, node) of the rig's diagnostics status.
    node : str or None
        Keep only this node's runs (``--node``).
    """
    event_runs = split_event_runs(events)
    pieces = []
    for gid, rows in odom_rows.items():
        own = split_pieces(rows, gid)
        pair = _continues(own)
        if pair is not None:
            names = sorted({r.node for r in event_runs}) or ['unknown']
            hint = ('; --node cannot separate them: this bag has no publisher GIDs (record '
                    'with this version of `flapping-ros record`)' if gid is None else '')
            raise FlappingInputError(
                f'{odom_topic}: messages of more than one publisher interleave (nodes: '
                f'{", ".join(names)}); the rigs cannot be analysed together{hint}')
        pieces.extend(own)
    pieces.sort(key=lambda p: p.first_log)
    piece_nodes = [_nodes_of(event_runs, p) for p in pieces]
    # Publishers whose messages overlap in wall time: refuse, or keep --node's.
    latest = None                   # the piece ending last among those before j
    for j in range(1, len(pieces)):
        if latest is None or pieces[j - 1].last_log > pieces[latest].last_log:
            latest = j - 1
        i = latest
        if pieces[j].first_log < pieces[i].last_log:
            names = sorted(piece_nodes[i] | piece_nodes[j]) or sorted(
                {r.node for r in event_runs})
            if node is None:
                raise FlappingInputError(
                    f'{odom_topic}: two publishers interleave (nodes: '
                    f'{", ".join(names) or "unknown"}); choose one rig with --node NAME')
            if not (piece_nodes[i] and piece_nodes[j]) or (
                    node in piece_nodes[i] and node in piece_nodes[j]):
                raise FlappingInputError(
                    f'{odom_topic}: two publishers interleave and --node {node} cannot '
                    'tell them apart (same node name, or no publisher GIDs to tie odom to '
                    'a node)')
    if node is not None:
        if not any(r.node == node for r in event_runs):
            known = ', '.join(sorted({r.node for r in event_runs})) or 'none'
            raise NodeNotInRig(f'--node {node}: no such node in the rig/parameters of the bag '
                               f'(nodes: {known})')
        keep = [i for i, p in enumerate(pieces) if not piece_nodes[i] or node in piece_nodes[i]]
        pieces = [pieces[i] for i in keep]
        piece_nodes = [piece_nodes[i] for i in keep]
        event_runs = [r for r in event_runs if r.node == node]
    # Each run of parameter events goes to the odom piece it arrived with.
    owners = {}
    for k, event_run in enumerate(event_runs):
        best = None
        for i, piece in enumerate(pieces):
            if piece_nodes[i] and event_run.node not in piece_nodes[i]:
                continue
            d = _distance(event_run.first_log, piece.first_log, piece.last_log)
            if best is None or d < best[0] or (d == best[0] == 0.0):
                best = (d, i)
        if best is not None:
            owners.setdefault(best[1], []).append(k)
    # Each diagnostics message goes to the one piece nearest in wall time (of its node).
    diagnostic_owner = {}
    for log, stamp, values, name in diagnostics:
        best = None
        for i, piece in enumerate(pieces):
            if piece_nodes[i] and name not in piece_nodes[i]:
                continue
            d = _distance(log, piece.first_log + START_SLACK_S, piece.last_log)
            if d <= DIAGNOSTICS_SLACK_S and (best is None or d < best[0]):
                best = (d, i)
        if best is not None:
            diagnostic_owner.setdefault(best[1], []).append((stamp, values))
    runs = []
    for i, piece in enumerate(pieces):
        mine = [event_runs[k] for k in owners.get(i, [])]
        notes = []
        if len(mine) > 1:
            # Several starts before one stream of samples: the samples belong to the last one.
            first_stamp = piece.rows[0, 0]
            usable = [r for r in mine if r.events[0][1] <= first_stamp] or mine
            chosen = usable[-1]
            notes.append(f'{len(mine) - 1} earlier rig start(s) without recorded samples '
                         'ignored')
            mine = [chosen]
        names = {r.node for r in mine}
        event_list = merge_same_stamp([(s, v) for r in mine for (_, s, v) in r.events])
        owner = next(iter(names)) if len(names) == 1 else (
            next(iter(piece_nodes[i])) if len(piece_nodes[i]) == 1 else None)
        diag = sorted(diagnostic_owner.get(i, []), key=lambda d: d[0])
        if not runs:
            cause = 'first'
        elif piece.rows[0, 0] < runs[-1].rows[-1, 0] or piece.gid is None:
            cause = 'restart'           # the simulation clock went back: a new start
        else:
            cause = 'new publisher'
        runs.append(Run(namespace, len(runs) + 1, owner, piece.gid, int(piece.rows[0, 5]),
                        cause, piece.rows, event_list, diag, notes))
    return runs


__all__ = ['EventRun', 'NodeNotInRig', 'OdomPiece', 'Run', 'build_runs', 'merge_same_stamp',
           'participant',
           'split_event_runs', 'split_pieces']
