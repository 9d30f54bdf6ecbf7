"""The table reader of the tests (test/helpers/tables.py) on tables written by hand."""
import pytest
from helpers.tables import record_table, table_rows

REPORT = '''[INFO] subscribed to /a
record: wrote bag (12 messages, 1.0 kB)
  topic       type                 messages  rate [Hz]   lost
  /a          std_msgs/msg/String        10       10.0      0
    publisher 0f0f: 5 messages, lost 0
  /long_name  std_msgs/msg/String         2                n/a
  /flapping_sim: missing stamps (counted by the rig): 7
'''


def test_cells_by_column_with_an_empty_cell_and_lines_that_are_not_rows():
    table = record_table(REPORT)
    assert table == {
        '/a': {'topic': '/a', 'type': 'std_msgs/msg/String', 'messages': '10',
               'rate [Hz]': '10.0', 'lost': '0'},
        '/long_name': {'topic': '/long_name', 'type': 'std_msgs/msg/String', 'messages': '2',
                       'rate [Hz]': '', 'lost': 'n/a'}}


def test_last_column_keeps_its_spaces_and_dashes_are_skipped():
    text = 'x  y  state\n-----------\n1  2  not settled\n3  4  flight\n\nafter\n'
    assert table_rows(text, ('x', 'y', 'state')) == [
        {'x': '1', 'y': '2', 'state': 'not settled'}, {'x': '3', 'y': '4', 'state': 'flight'}]


def test_a_table_that_is_not_the_expected_one_is_an_error():
    with pytest.raises(AssertionError, match='no table with the columns'):
        table_rows('a  b  c\n1  2  3\n', ('a', 'c'))           # a column not named
    with pytest.raises(AssertionError, match="under the columns 'a' and 'b'"):
        table_rows('a  b  c\n1234567  3\n', ('a', 'b', 'c'))   # cells run into each other
