"""Decode CDR messages with the ``ros2msg`` schema stored in a bag (no ROS import).

The schema text is the one rosbag2 writes (the type's ``.msg`` followed by its dependencies,
each after a line of 80 ``=`` and ``MSG: pkg/Type``). :func:`compile_decoder` turns it into a
function ``decode(data) -> dict`` with one flat entry per leaf field, keyed by its dotted path
(``'pose.pose.position.x'``, ``'header.stamp.sec'``); sequences and arrays of messages become
lists of such dicts, arrays of numbers tuples. Runs of equally sized numbers (e.g. the 43
float64 of a PoseWithCovariance) are read with one ``struct`` call, which makes this several
times faster than a field-by-field decoder; ``mcap_ros2``'s decoder is the independent check in
the tests.

Encoding: plain CDR (XCDR1) little or big endian, as Fast DDS and Cyclone DDS send ROS 2
messages: each number aligned to its size relative to the end of the 4-byte encapsulation
header, strings as uint32 length (with the terminating NUL) plus bytes, sequences as uint32
count plus elements.
"""
import re
import struct

from flapping_ros.bag.type_names import full_type_name, split_type_name
from flapping_ros.util.errors import FlappingInputError

_NUMBERS = {'bool': '?', 'byte': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
            'int16': 'h', 'uint16': 'H', 'int32': 'i', 'uint32': 'I', 'int64': 'q',
            'uint64': 'Q', 'float32': 'f', 'float64': 'd'}
_STRINGS = {'string', 'wstring'}
_DELIMITER = re.compile(r'^={80}\s*$', re.MULTILINE)
_FIELD = re.compile(r'^\s*([A-Za-z][\w/]*)(<=\d+)?(\[(<=)?(\d*)\])?\s+([A-Za-z]\w*)\s*(.*)$')


def parse_schema(schema_name, text):
    """``{type name: [(field type, array kind, length, field name)]}`` of a ros2msg schema.

    array kind: None (single), 'fixed' (length N) or 'sequence' (bounded or not).
    Constants (``NAME=value``) and comments are skipped.
    """
    blocks = _DELIMITER.split(text)
    definitions = {}
    for index, block in enumerate(blocks):
        lines = block.splitlines()
        if index == 0:
            name = full_type_name(schema_name)
        else:
            while lines and not lines[0].strip():
                lines.pop(0)
            if not lines or not lines[0].startswith('MSG:'):
                raise FlappingInputError(
                    f'schema of {schema_name}: dependency block {index} has no "MSG:" line')
            declared = lines.pop(0)[4:].strip()
            name = full_type_name(declared)
        package = split_type_name(name)[0]
        fields = []
        for line in lines:
            line = line.split('#', 1)[0].strip()
            if not line:
                continue
            match = _FIELD.match(line)
            if match is None:
                raise FlappingInputError(f'schema of {schema_name}: cannot parse line {line!r}')
            field_type, _, array, bounded, length, field_name, rest = match.groups()
            if rest.startswith('='):
                continue  # a constant
            if field_type not in _NUMBERS and field_type not in _STRINGS:
                field_type = full_type_name(field_type, package)
            if array is None:
                kind, count = None, 1
            elif length and not bounded:
                kind, count = 'fixed', int(length)
            else:
                kind, count = 'sequence', 0
            fields.append((field_type, kind, count, field_name))
        definitions[name] = fields
    return definitions


def _plan(type_name, definitions, prefix=''):
    """Flatten ``type_name`` into decoding steps (see module docstring)."""
    if type_name not in definitions:
        raise FlappingInputError(f'schema has no definition of {type_name}')
    steps = []
    for field_type, kind, count, field_name in definitions[type_name]:
        key = prefix + field_name
        if field_type in _NUMBERS:
            code = _NUMBERS[field_type]
            if kind == 'sequence':
                steps.append(('numbers', code, key))
                continue
            size = struct.calcsize(code)
            last = steps[-1] if steps else None
            if last and last[0] == 'fixed' and last[1] == size:
                last[2].append((code, count, key))
            else:
                steps.append(('fixed', size, [(code, count, key)]))
        elif field_type in _STRINGS:
            if field_type == 'wstring':
                raise FlappingInputError(f'wstring field {key} is not supported')
            steps.append(('string', kind, count, key))
        elif kind is None:
            steps.extend(_plan(field_type, definitions, key + '.'))
        else:
            steps.append(('messages', kind, count, _plan(field_type, definitions), key))
    return steps


def _finalise(steps):
    """Turn 'fixed' groups into (struct format, keys) pairs."""
    result = []
    for step in steps:
        if step[0] == 'fixed':
            fmt = ''.join(f'{count}{code}' if count > 1 else code for code, count, _ in step[2])
            layout = [(count, key) for _, count, key in step[2]]
            result.append(('fixed', step[1], fmt, struct.calcsize('<' + fmt), layout))
        elif step[0] == 'messages':
            result.append(step[:3] + (_finalise(step[3]), step[4]))
        else:
            result.append(step)
    return result


def _run(steps, data, position, order, out):
    for step in steps:
        kind = step[0]
        if kind == 'fixed':
            _, size, fmt, nbytes, layout = step
            position += (-(position - 4)) % size
            values = struct.unpack_from(order + fmt, data, position)
            position += nbytes
            index = 0
            for count, key in layout:
                if count == 1:
                    out[key] = values[index]
                else:
                    out[key] = values[index:index + count]
                index += count
        elif kind == 'string':
            _, array, count, key = step
            if array == 'sequence':
                position += (-(position - 4)) % 4
                (count,) = struct.unpack_from(order + 'I', data, position)
                position += 4
            items = []
            for _ in range(count):
                position += (-(position - 4)) % 4
                (length,) = struct.unpack_from(order + 'I', data, position)
                start = position + 4
                position = start + length
                items.append(bytes(data[start:position - 1]).decode('utf-8', 'replace')
                             if length else '')
            out[key] = items if array else items[0]
        elif kind == 'numbers':
            _, code, key = step
            position += (-(position - 4)) % 4
            (count,) = struct.unpack_from(order + 'I', data, position)
            position += 4
            size = struct.calcsize(code)
            if count:
                position += (-(position - 4)) % size
            out[key] = struct.unpack_from(f'{order}{count}{code}', data, position)
            position += count * size
        else:  # messages
            _, array, count, substeps, key = step
            if array == 'sequence':
                position += (-(position - 4)) % 4
                (count,) = struct.unpack_from(order + 'I', data, position)
                position += 4
            items = []
            for _ in range(count):
                item = {}
                position = _run(substeps, data, position, order, item)
                items.append(item)
            out[key] = items
    return position


def compile_decoder(schema_name, schema_text):
    """``decode(data) -> dict`` for CDR messages of type ``schema_name`` (see module docstring).

    Kept over rosbags: 5.8 us per Odometry vs 9.1-9.6 us (ratio 0.61-0.64, bench_cdr_decode.py).

    Raises FlappingInputError for a schema it cannot parse; ``decode`` raises ValueError for
    bytes that do not fit the schema.
    """
    definitions = parse_schema(schema_name, schema_text)
    steps = _finalise(_plan(full_type_name(schema_name), definitions))

    def decode(data):
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise ValueError('not a plain CDR message (unknown encapsulation header)')
        out = {}
        try:
            _run(steps, data, 4, '<' if data[1] == 1 else '>', out)
        except struct.error as error:
            raise ValueError(f'message shorter than its schema {schema_name} ({error})') from None
        return out

    return decode


__all__ = ['compile_decoder', 'parse_schema']
