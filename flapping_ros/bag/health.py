"""The health of an MCAP bag as the reader found it: closed or not, damaged ranges, truncation.

No ROS import. :class:`BagHealth` is what :attr:`flapping_ros.bag.reader.BagReader.health`
holds; :func:`health_lines` turns it into the one-line-per-problem text that ``analyze``,
``replay`` and ``bag info`` print.

A *damaged range* is a stretch of the file the reader could not use: a chunk whose CRC does not
match, whose compressed data does not decompress, or a record whose length field is absurd
(the reader then resynchronises on the next plausible record). Its ``messages_lost`` is exact
when the message index records written after the chunk are intact (they list every message of
the chunk, per channel), and ``None`` (unknown) otherwise: never a guess.
"""
import dataclasses
import datetime
import typing


def _utc(nanoseconds):
    seconds, rest = divmod(int(nanoseconds), 1_000_000_000)
    try:
        stamp = datetime.datetime.fromtimestamp(seconds, datetime.timezone.utc)
    except (OverflowError, OSError, ValueError):
        return f'{nanoseconds} ns'
    return stamp.strftime('%Y-%m-%d %H:%M:%S') + f'.{rest // 1_000_000:03d}'


class _Range(typing.NamedTuple):
    start: int                 #: first byte of the damaged range [byte offset]
    end: int                   #: first byte after it [byte offset]
    messages_lost: typing.Optional[int]   #: exact count, or None when unknowable
    reason: str                #: what was wrong, e.g. 'chunk CRC mismatch'


class DamagedRange(_Range):
    """Bytes ``[start, end)`` of the file that could not be read.

    A 4-tuple ``(start, end, messages_lost, reason)``; ``log_times`` is (first, last) log time
    [ns since the epoch] of the messages lost when the chunk's header or index tells it, else
    None; ``lost_by_topic`` is ``{topic: count}`` when ``messages_lost`` is known (from the
    message index records, per channel), else None.
    """

    def __new__(cls, start, end, messages_lost, reason, log_times=None, lost_by_topic=None):
        self = super().__new__(cls, start, end, messages_lost, reason)
        self.log_times = log_times
        self.lost_by_topic = lost_by_topic
        return self

    def as_dict(self):
        """JSON-ready form."""
        return dict(self._asdict(), log_times=self.log_times, lost_by_topic=self.lost_by_topic)

    def describe(self):
        """``bytes A-B (N bytes): M messages lost (reason)``, one line."""
        lost = ('an unknown number of messages lost' if self.messages_lost is None
                else f'{self.messages_lost} message{"s" if self.messages_lost != 1 else ""} '
                'lost')
        if self.lost_by_topic:
            lost += ' (' + ', '.join(f'{topic} {count}' for topic, count
                                     in sorted(self.lost_by_topic.items())) + ')'
        when = ''
        if self.log_times is not None and self.log_times[0] <= self.log_times[1]:
            first, last = (_utc(t) for t in self.log_times)
            when = f', logged {first} to {last} UTC'
        return (f'bytes {self.start}-{self.end} ({self.end - self.start} bytes) damaged: '
                f'{lost}{when} ({self.reason})')


@dataclasses.dataclass
class BagHealth:
    """What reading the file showed about its state.

    Attributes
    ----------
    complete : bool
        The file was closed (footer and a consistent summary) and nothing in it is damaged.
    closed : bool
        The file has a readable summary section and footer (a recorder closed it).
    truncated_at : int or None
        Byte offset where an incomplete record starts (the file ends inside it); None if the
        file ends on a record boundary.
    size : int
        File size [bytes].
    damaged : list of DamagedRange
        Damaged ranges, in file order.
    undecodable : dict
        ``{channel id: message count}`` of messages whose channel definition was lost in a
        damaged range (they cannot be decoded and are not returned).
    summary_problem : str or None
        Why a summary section that is present could not be used (e.g. its CRC), else None.
    """

    complete: bool = False
    closed: bool = False
    truncated_at: typing.Optional[int] = None
    size: int = 0
    damaged: list = dataclasses.field(default_factory=list)
    undecodable: dict = dataclasses.field(default_factory=dict)
    summary_problem: typing.Optional[str] = None

    @property
    def recovered(self):
        """True if the file was not closed (no summary): read record by record."""
        return not self.closed

    @property
    def messages_lost(self):
        """Total messages lost in damaged ranges; None if any range's count is unknown."""
        counts = [d.messages_lost for d in self.damaged]
        if any(c is None for c in counts):
            return None
        return sum(counts) + sum(self.undecodable.values())

    def as_dict(self):
        """JSON-ready form."""
        return {'complete': self.complete, 'closed': self.closed,
                'truncated_at': self.truncated_at, 'size': self.size,
                'damaged': [d.as_dict() for d in self.damaged],
                'undecodable': {str(k): v for k, v in self.undecodable.items()},
                'summary_problem': self.summary_problem}


def health_lines(health, path, message_count):
    """One line per problem (damaged range, truncation, not closed); empty if healthy.

    ``message_count`` is the number of messages that could be read.
    """
    lines = [f'{path}: {d.describe()}; read on after it' for d in health.damaged]
    if health.undecodable:
        channels = ', '.join(str(c) for c in sorted(health.undecodable))
        lines.append(f'{path}: {sum(health.undecodable.values())} messages on channel(s) '
                     f'{channels} cannot be decoded: their channel definition was in a '
                     'damaged range')
    if not health.closed:
        if health.summary_problem:
            text = (f'{path}: {health.summary_problem}, so it was read record by record: '
                    f'recovered {message_count} messages from complete chunks')
        else:
            text = (f'{path} was not closed (recorder killed?): no summary, recovered '
                    f'{message_count} messages from complete chunks')
        if health.truncated_at is not None:
            text += (f'; truncated at byte {health.truncated_at} of {health.size}: '
                     f'{health.size - health.truncated_at} bytes at the end were incomplete '
                     'and skipped')
        lines.append(text)
    elif health.truncated_at is not None:
        lines.append(f'{path}: truncated at byte {health.truncated_at} of {health.size}')
    return lines


__all__ = ['BagHealth', 'DamagedRange', 'health_lines']
