"""A closed, indexed copy of a killed, disk-full, truncated or damaged bag (no ROS import).

:func:`repair_bag` reads the input with the salvaging :class:`~flapping_ros.bag.reader.BagReader`
(every intact chunk; damaged ranges and a torn tail skipped) and writes a new bag directory:
``<OUT>/<OUT name>_0.mcap`` with a summary (statistics, chunk and message indexes), the
``rosbag2`` metadata record, and ``metadata.yaml``. Every MCAP schema and channel is kept as it
was (topic, message encoding, channel metadata such as ``offered_qos_profiles``,
``topic_type_hash``, ``publisher_gid``), and every readable message with its log time, publish
time, sequence number and bytes, in file order. The input is only read, never written.
The copy is written under a temporary name next to OUT and renamed when complete, so OUT is
either a whole bag or absent.
"""
import dataclasses
import os
import shutil
from pathlib import Path

from flapping_ros.bag.metadata import (
    PROFILE,
    TopicInfo,
    bag_metadata,
    dump_yaml,
    write_metadata_yaml,
)
from flapping_ros.bag.reader import BagReader
from flapping_ros.util.errors import FlappingInputError

#: Chunk size of the copy [bytes] (the recorder's default).
CHUNK_SIZE = 256 * 1024


@dataclasses.dataclass
class RepairResult:
    """What :func:`repair_bag` wrote: the bag directory, counts, and the input's health."""

    output: Path
    mcap_path: Path
    message_count: int
    topic_counts: dict
    health: object       # the input's BagHealth
    warnings: list       # the input reader's warnings (one line per problem)


def _bag_directory(bag):
    """The rosbag2 directory ``bag`` belongs to, or None for a loose .mcap file."""
    path = Path(bag)
    if path.is_dir():
        return path
    if path.name == 'metadata.yaml' or (path.parent / 'metadata.yaml').exists():
        return path.parent
    return None


def default_output(bag):
    """``<BAG>_repaired`` next to the input bag directory (``x.mcap`` -> ``x_repaired``)."""
    directory = _bag_directory(bag)
    path = os.path.normpath(str(directory if directory is not None else bag))
    if path.endswith('.mcap'):
        path = path[:-len('.mcap')]
    return Path(path + '_repaired')


def _check_output(source, output):
    output = Path(output)
    if output.exists() or output.is_symlink():
        raise FlappingInputError(f'output {output} already exists; choose another name with -o '
                                 'or remove it')
    if output.name in ('', '.', '..'):
        raise FlappingInputError(f'output {str(output)!r} is not a usable directory name')
    parent = output.absolute().parent.resolve()
    if not parent.is_dir():
        raise FlappingInputError(f'the directory {parent} for the output does not exist; '
                                 'create it first or choose another -o')
    directory = _bag_directory(source)
    if directory is not None:
        inside = directory.resolve()
        if parent == inside or inside in parent.parents:
            raise FlappingInputError(f'output {output} is inside the input bag {directory}; '
                                     'write the copy next to it (the input is never modified)')
    return output


def repair_bag(source, output=None, compression='zstd'):
    """Write a closed, indexed copy of bag ``source`` to the new directory ``output``.

    Parameters
    ----------
    source : path
        Bag directory or .mcap file (possibly killed, truncated or damaged).
    output : path, optional
        New bag directory (default :func:`default_output`); must not exist.
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression of the copy.

    Returns
    -------
    RepairResult
    """
    from mcap.writer import CompressionType, Writer

    reader = BagReader(source)
    if reader.profile != PROFILE:     # pragma: no cover - BagReader refuses other profiles
        raise FlappingInputError(f'{source}: not a ROS 2 bag')
    output = _check_output(source, default_output(source) if output is None else output)
    kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
             'none': CompressionType.NONE}
    temporary = output.parent / f'.{output.name}.partial-{os.getpid()}'
    file_name = f'{output.name}_0.mcap'
    try:
        temporary.mkdir()
        counts = {}
        first = last = None
        with open(temporary / file_name, 'wb') as stream:
            writer = Writer(stream, chunk_size=CHUNK_SIZE, compression=kinds[compression])
            writer.start(profile=PROFILE, library=f'flapping_ros bag repair ({reader.library})')
            schema_ids = {0: 0}
            for old_id in sorted(reader.schemas):
                name, encoding, text = reader.schemas[old_id]
                schema_ids[old_id] = writer.register_schema(
                    name=name, encoding=encoding, data=text.encode('utf-8'))
            channel_ids = {}
            for old_id in sorted(reader.channels):
                channel = reader.channels[old_id]
                channel_ids[old_id] = writer.register_channel(
                    topic=channel.topic, message_encoding=channel.message_encoding,
                    schema_id=schema_ids.get(channel.schema_id, 0),
                    metadata=dict(channel.metadata))
            for message in reader.messages(in_log_time_order=False):
                writer.add_message(channel_ids[message.channel_id], message.log_time,
                                   message.data, message.publish_time, message.sequence)
                counts[message.topic] = counts.get(message.topic, 0) + 1
                first = message.log_time if first is None else min(first, message.log_time)
                last = message.log_time if last is None else max(last, message.log_time)
            for name, data in reader.metadata_records():
                if name != 'rosbag2':
                    writer.add_metadata(name, data)
            topics = [TopicInfo(name=info.name, type=info.type, qos_profiles=info.qos_profiles,
                                type_hash=info.type_hash,
                                definition_encoding=info.definition_encoding,
                                definition=info.definition, message_count=counts.get(name, 0),
                                serialization_format=info.serialization_format)
                      for name, info in reader.topics.items()]
            total = sum(counts.values())
            original = reader.metadata or {}
            custom = dict(original.get('custom_data') or {})
            custom['flapping_ros.repaired_from'] = str(reader.mcap_path)
            metadata = bag_metadata(topics, [(file_name, first or 0, last or 0, total)],
                                    ros_distro=original.get('ros_distro') or 'jazzy',
                                    custom_data=custom)
            writer.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(metadata)})
            writer.finish()
        write_metadata_yaml(temporary, metadata)
        check = BagReader(temporary)
        if not check.complete or check.message_count != total:  # pragma: no cover - self-check
            raise FlappingInputError(f'the copy in {temporary} does not read back complete '
                                     f'({check.message_count} of {total} messages)')
        os.rename(temporary, output)
    except OSError as error:
        shutil.rmtree(temporary, ignore_errors=True)
        raise FlappingInputError(f'cannot write {output}: {error.strerror or error}; free some '
                                 'space or choose another -o (the input is unchanged)') from None
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return RepairResult(output, output / file_name, total, counts, reader.health,
                        list(reader.warnings))


__all__ = ['CHUNK_SIZE', 'RepairResult', 'default_output', 'repair_bag']
