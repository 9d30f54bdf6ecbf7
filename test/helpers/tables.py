"""Read a printed fixed-width table by column (the recorder's report, the analyze table).

The header is found by its column names; the columns are the stretches of the header and the
rows that are not blank in every one of them (a cell is separated from the next by at least one
space in every line), each named by the header name it overlaps. A stretch that overlaps two
names, or none, is an error: the table is not what the test expects. The last column runs to
the end of the line (its cells may contain spaces).
"""
import re


def _header_spans(line, columns):
    spans, at = [], 0
    for name in columns:
        match = re.compile(r'(?<!\S)' + re.escape(name) + r'(?!\S)').search(line, at)
        if match is None:
            return None
        spans.append(match.span())
        at = match.end()
    rest = ''.join(c for i, c in enumerate(line) if not any(a <= i < b for a, b in spans))
    return spans if not rest.strip() else None


def table_rows(text, columns, is_row=None):
    """The rows under the header with exactly ``columns``, as dicts column -> cell (stripped).

    Parameters
    ----------
    text : str
        Printed output holding the table (other lines before and after are fine).
    columns : sequence of str
        Every header name, in order (a name may contain spaces, e.g. ``'rate [Hz]'``).
    is_row : callable, optional
        ``is_row(line)`` says which lines after the header are rows (default: every line up to
        the first blank one, a line of dashes skipped).

    Returns
    -------
    list of dict
        One dict per row; an empty cell is ``''``.
    """
    lines = text.splitlines()
    for index, header in enumerate(lines):
        spans = _header_spans(header, columns)
        if spans:
            break
    else:
        raise AssertionError(f'no table with the columns {list(columns)} in:\n{text}')
    rows = []
    for line in lines[index + 1:]:
        if is_row is None and not line.strip():
            break
        if set(line.strip()) == {'-'}:
            continue
        if is_row is None or is_row(line):
            rows.append(line)
    width = max(len(line) for line in [header] + rows)
    padded = [line.ljust(width) for line in [header] + rows]
    used = [any(line[i] != ' ' for line in padded) for i in range(width)]
    last_start = spans[-1][0]
    bounds = [[None, None] for _ in columns]
    i = 0
    while i < width:
        if not used[i]:
            i += 1
            continue
        start = i
        while i < width and used[i]:
            i += 1
        names = [k for k, (a, b) in enumerate(spans) if a < i and start < b]
        if not names and start >= last_start:
            names = [len(columns) - 1]
        if len(names) != 1:
            what = ('no column' if not names
                    else 'the columns ' + ' and '.join(repr(columns[k]) for k in names))
            raise AssertionError(f'text at characters {start}-{i} of the table lies under '
                                 f'{what}:\n' + '\n'.join([header] + rows))
        k = names[0]
        bounds[k][0] = start if bounds[k][0] is None else bounds[k][0]
        bounds[k][1] = i
    return [{name: line[a:b].strip() for name, (a, b) in zip(columns, bounds)}
            for line in padded[1:]]


#: The columns of ``flapping-ros analyze`` (flapping_ros/cli/analyze.py, table_lines).
ANALYZE_COLUMNS = ('rig', 'run', 'seg', 't_from', 't_to', 'Re_f', 'A', 'M', 'tau_fit',
                   'tau_model', 'St', 'St_model', 'dSt', 'Re_U', 'Re_U_model', 'state')
#: The columns of the recorder's report (flapping_ros/ros/record_node.py, report_lines).
RECORD_COLUMNS = ('topic', 'type', 'messages', 'rate [Hz]', 'lost')


def analyze_table(text):
    """The segment rows of the analyze table in ``text`` (its notes and legend left out)."""
    return table_rows(text, ANALYZE_COLUMNS,
                      is_row=lambda line: line.strip() and not line.startswith(
                          (' ', 'notes:', "t' in ")))


def record_table(text):
    """The recorder's report in ``text`` by topic: ``{topic: row}`` (publisher lines left out)."""
    rows = table_rows(text, RECORD_COLUMNS, is_row=lambda line: line.startswith('  /')
                      and not line.split()[0].endswith(':'))
    by_topic = {row['topic']: row for row in rows}
    assert len(by_topic) == len(rows), rows
    return by_topic
