"""The one parser of ROS type names, and schemas composed from texts the caller gives (no ROS)."""
import pytest

from flapping_ros.bag.message_definitions import DEFINITION_DELIMITER, compose_definition
from flapping_ros.bag.type_names import full_type_name, split_type_name
from flapping_ros.util.errors import FlappingInputError


@pytest.mark.parametrize('name, package, expected', [
    ('nav_msgs/msg/Odometry', None, ('nav_msgs', 'msg', 'Odometry')),
    ('std_msgs/Header', None, ('std_msgs', 'msg', 'Header')),
    ('Vector3', 'geometry_msgs', ('geometry_msgs', 'msg', 'Vector3')),
    ('std_srvs/srv/Trigger', None, ('std_srvs', 'srv', 'Trigger')),
])
def test_split_accepts_the_three_forms(name, package, expected):
    assert split_type_name(name, package) == expected
    assert full_type_name(name, package) == '/'.join(expected)


@pytest.mark.parametrize('name, package', [
    ('Odometry', None),              # bare type without its package
    ('a/b/c/D', None),               # too many parts
    ('nav_msgs//Odometry', None),    # empty part
    ('/msg/Odometry', None),         # empty package
    ('nav_msgs/msg/', None),         # empty type
    ('nav msgs/msg/Odometry', None),  # space inside a part
    ('nav_msgs/msg/Odometry\n', None),  # trailing newline
    ('9pkg/msg/Type', None),         # part not starting with a letter
    ('', 'std_msgs'),                # empty name even with a package
    (None, None),                    # not text
])
def test_split_refuses_with_one_line(name, package):
    with pytest.raises(FlappingInputError) as error:
        split_type_name(name, package)
    assert '\n' not in str(error.value) and 'pkg/msg/Type' in str(error.value)


def test_compose_definition_from_texts_the_caller_gives():
    texts = {('a_msgs/msg/Outer', '.msg'): 'b_msgs/Inner[] many\nInner2 one # comment\n',
             ('b_msgs/Inner', '.msg'): 'float64 x\n',
             ('a_msgs/Inner2', '.msg'): 'b_msgs/Inner nested\nuint8 K=1\n'}
    asked = []

    def interface_text(name, extension):
        asked.append((name, extension))
        return texts.get((name, extension))

    encoding, text = compose_definition('a_msgs/msg/Outer', interface_text)
    # rosbag2's layout: depth first, dependencies sorted, each once.
    assert encoding == 'ros2msg'
    assert text == (texts['a_msgs/msg/Outer', '.msg']
                    + '\n' + DEFINITION_DELIMITER + 'MSG: a_msgs/Inner2\n'
                    + texts['a_msgs/Inner2', '.msg']
                    + '\n' + DEFINITION_DELIMITER + 'MSG: b_msgs/Inner\n'
                    + texts['b_msgs/Inner', '.msg'])
    assert len(asked) == len(set(asked)) == 3


def test_compose_definition_falls_back_to_idl_and_refuses_missing_types():
    texts = {('p/msg/T', '.idl'): '#include "p/msg/U.idl"\nmodule p {};\n',
             ('p/msg/U', '.idl'): 'module p { struct U {}; };\n'}
    encoding, text = compose_definition('p/msg/T', lambda n, e: texts.get((n, e)))
    assert encoding == 'ros2idl'
    assert text == (DEFINITION_DELIMITER + 'IDL: p/msg/T\n' + texts['p/msg/T', '.idl']
                    + '\n' + DEFINITION_DELIMITER + 'IDL: p/msg/U\n' + texts['p/msg/U', '.idl'])
    with pytest.raises(FlappingInputError, match='no .msg or .idl definition of q/msg/V'):
        compose_definition('q/msg/V', lambda n, e: None)
