"""What ``ros2 bag info`` prints about a bag, plus its health (no ROS import).

:func:`info_lines` gives the files, bag size, storage id, ROS distro, duration, start, end,
message count and per-topic name, type, count and serialization format (in rosbag2's layout),
then the health: complete (closed, with a summary, and a metadata.yaml that agrees with the
file), recovered (not closed: no summary, e.g. the recorder was killed or the disk was full),
damaged ranges with their byte ranges and the messages lost, truncation.
"""
import datetime

from flapping_ros.bag.metadata import METADATA_FILE, STORAGE_IDENTIFIER

_INDENT = ' ' * 19


def format_size(size):
    """rosbag2's human-readable size: ``512 B``, ``17.5 KiB``, ``1.1 MiB`` ..."""
    units = ['B', 'KiB', 'MiB', 'GiB', 'TiB']
    value, unit = float(size), 0
    while value >= 1024 and unit < len(units) - 1:
        value /= 1024
        unit += 1
    return f'{int(value)} B' if unit == 0 else f'{value:.1f} {units[unit]}'


def format_time(nanoseconds):
    """``Dec 15 2026 06:59:53.640971815 (1797317993.640971815)`` (local time, as rosbag2)."""
    seconds, rest = divmod(int(nanoseconds), 1_000_000_000)
    stamp = datetime.datetime.fromtimestamp(seconds)
    return f'{stamp.strftime("%b %d %Y %H:%M:%S")}.{rest:09d} ({seconds}.{rest:09d})'


def metadata_problems(reader):
    """How metadata.yaml disagrees with the messages read (empty list: consistent or absent)."""
    info = reader.metadata
    if info is None:
        return []
    problems = []
    if info.get('message_count') != reader.message_count:
        problems.append(f'{METADATA_FILE} says {info.get("message_count")} messages, '
                        f'{reader.message_count} can be read')
    listed = {}
    for entry in info.get('topics_with_message_count') or []:
        try:
            listed[entry['topic_metadata']['name']] = entry['message_count']
        except (KeyError, TypeError):
            problems.append(f'{METADATA_FILE} has an unreadable topic entry')
    for name, topic in reader.topics.items():
        if name in listed and listed[name] != topic.message_count:
            problems.append(f'{name}: {METADATA_FILE} says {listed[name]}, '
                            f'{topic.message_count} can be read')
    missing = sorted(set(reader.topics) - set(listed))
    if missing:
        problems.append(f'{METADATA_FILE} does not list {", ".join(missing)}')
    return problems


def health_summary(reader):
    """``(state, lines)``: 'complete', 'recovered' or 'damaged', and a line per finding."""
    health = reader.health
    lines = []
    has_metadata = (reader.mcap_path.parent / METADATA_FILE).exists()
    problems = metadata_problems(reader)
    if health.damaged:
        state = 'damaged'
    elif not health.closed or health.truncated_at is not None:
        state = 'recovered'
    elif not has_metadata or problems or reader.metadata is None:
        state = 'recovered'
    else:
        state = 'complete'
    if health.closed:
        lines.append('closed: summary and chunk indexes present')
    elif health.summary_problem:
        lines.append(f'{health.summary_problem}: read record by record')
    else:
        lines.append('not closed (recorder killed or disk full?): no summary; read record by '
                     'record')
    if health.truncated_at is not None:
        lines.append(f'truncated at byte {health.truncated_at} of {health.size}: the last '
                     f'{health.size - health.truncated_at} bytes are an incomplete record')
    for damaged in health.damaged:
        lines.append(damaged.describe())
    if health.undecodable:
        lines.append(f'{sum(health.undecodable.values())} messages cannot be decoded: their '
                     'channel definition was in a damaged range')
    if not has_metadata:
        lines.append(f'no {METADATA_FILE}')
    elif reader.metadata is None:
        lines.append(f'{METADATA_FILE} unreadable')
    lines.extend(problems)
    if state != 'complete':
        lines.append('`flapping-ros bag repair BAG` writes a closed, indexed copy with '
                     f'{METADATA_FILE}')
    return state, lines


def info_lines(reader):
    """The text of ``flapping-ros bag info`` for an open :class:`BagReader`."""
    metadata = reader.metadata or {}
    count = reader.message_count
    start, end = reader.first_log_time, reader.last_log_time
    duration = end - start if count else 0
    lines = [f'Files:             {reader.mcap_path.name}',
             f'Bag size:          {format_size(reader.size)}',
             f'Storage id:        {metadata.get("storage_identifier", STORAGE_IDENTIFIER)}',
             f'ROS Distro:        {metadata.get("ros_distro", "unknown")}',
             f'Duration:          {duration // 1_000_000_000}.{duration % 1_000_000_000:09d}s',
             f'Start:             {format_time(start) if count else "-"}',
             f'End:               {format_time(end) if count else "-"}',
             f'Messages:          {count}']
    topics = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
              f'Serialization Format: {t.serialization_format}'
              for t in reader.topics.values()]
    lines.append('Topic information: ' + (topics[0] if topics else ''))
    lines.extend(_INDENT + line for line in topics[1:])
    state, findings = health_summary(reader)
    lines.append(f'Health:            {state}')
    lines.extend(_INDENT + line for line in findings)
    return lines


__all__ = ['format_size', 'format_time', 'health_summary', 'info_lines', 'metadata_problems']
