"""The sim node's parameters in ROS terms: descriptors, start-up values, parameter files.

The parameters themselves are one table, :data:`flapping_ros.rig.settings.SIM_PARAMETERS`;
this module turns its rows into ``ParameterDescriptor``s (description, range, constraints),
reads the ``-p`` / ``--params-file`` values a node was started with through public rclpy API
only, and checks a parameter file before rcl parses it (so a malformed one gets one clear line).
"""
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.parameter import Parameter

from flapping_ros.model.constants import CONSTANT_SPECS, load_yaml_mapping
from flapping_ros.model.integrate import STEP_RULE
from flapping_ros.rig.frames import default_frame_prefix
from flapping_ros.rig.settings import SIM_PARAMETERS, SimSettings
from flapping_ros.util.errors import FlappingInputError

#: Names rclpy declares itself; allowed in parameter files without a warning.
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def descriptor(spec):
    """The ROS ParameterDescriptor of one :class:`~flapping_ros.rig.settings.ParameterSpec`.

    Floats get their closed range (``floating_point_range``) and, where the range alone does
    not say it, ``additional_constraints``: an excluded lower bound, the dt rule
    (:data:`flapping_ros.model.integrate.STEP_RULE`), whole numbers.
    """
    result = ParameterDescriptor(name=spec.name, description=spec.description,
                                 read_only=spec.read_only)
    if spec.kind == 'bool':
        result.type = ParameterType.PARAMETER_BOOL
        return result
    if spec.kind == 'string':
        result.type = ParameterType.PARAMETER_STRING
        result.additional_constraints = 'empty, or ends in "/"; no leading "/"'
        return result
    result.type = ParameterType.PARAMETER_DOUBLE
    result.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                      to_value=float(spec.high), step=0.0)]
    if spec.name in CONSTANT_SPECS and not CONSTANT_SPECS[spec.name][3]:
        result.additional_constraints = f'> {spec.low:g} (lower bound excluded)'
    elif not spec.low_inclusive:
        result.additional_constraints = f'> {spec.low:g} (lower bound excluded)'
    elif spec.name == 'dt':
        result.additional_constraints = STEP_RULE
    elif spec.integer:
        result.additional_constraints = 'a whole number (integers are accepted)'
    return result


def requested_settings(node):
    """The settings a node was started with (``-p``, ``--params-file``), validated.

    Public rclpy API only: the node must be created with
    ``automatically_declare_parameters_from_overrides=True``, so every override is a declared
    parameter here. Each of ours is read back (``get_parameter``) and undeclared, to be
    declared again with its descriptor and the validated value (:func:`declare_all`); an
    unknown one is warned about and undeclared.

    Raises
    ------
    FlappingInputError
        ``bad start-up parameter: <reason>`` (one line) for a bad value or combination.
    """
    values = {'frame_prefix': default_frame_prefix(node.get_namespace())}
    for name in node.list_parameters([], 0).names:
        if name in SIM_PARAMETERS:
            values[name] = node.get_parameter(name).value
            node.undeclare_parameter(name)
        elif name not in RCLPY_PARAMETERS and not name.startswith('qos_overrides.'):
            node.get_logger().warning(
                f'ignoring unknown parameter {name!r}; known: {", ".join(SIM_PARAMETERS)}')
            node.undeclare_parameter(name)
    try:
        return SimSettings.from_mapping(values)
    except FlappingInputError as error:
        raise FlappingInputError(f'bad start-up parameter: {error}') from None


def declare_all(node, settings):
    """Declare every parameter of the table with its descriptor and its value in ``settings``."""
    for name, spec in SIM_PARAMETERS.items():
        node.declare_parameter(name, settings.value(name), descriptor(spec),
                               ignore_override=True)


def coerce_numbers(parameters):
    """Pre-set callback: integers for float parameters (``ros2 param set ... re_f 100``)
    become doubles; everything else passes unchanged."""
    result = []
    for parameter in parameters:
        spec = SIM_PARAMETERS.get(parameter.name)
        if (spec is not None and spec.kind == 'float'
                and parameter.type_ == Parameter.Type.INTEGER):
            parameter = Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
        result.append(parameter)
    return result


def changes_of(parameters):
    """``{name: value}`` of the parameters of the table among ``parameters``."""
    return {p.name: p.value for p in parameters if p.name in SIM_PARAMETERS}


def split_ros_args(argv):
    """(own arguments, the ROS arguments' ``--params-file`` paths) as rcl would split them."""
    own, files, in_ros, expect_file = [], [], False, False
    for arg in argv:
        if expect_file:
            files.append(arg)
            expect_file = False
        elif arg == '--ros-args':
            in_ros = True
        elif in_ros and arg == '--':
            in_ros = False
        elif in_ros:
            expect_file = arg == '--params-file'
        else:
            own.append(arg)
    return own, files


def check_params_file(path, node_name='flapping_sim'):
    """Check a ROS parameter file before rcl reads it (one-line FlappingInputError).

    Every top-level entry is a node name (possibly nested by namespace, ``rig1: {flapping_sim:
    ...}``) that ends in a ``ros__parameters`` mapping.
    """
    def check(name, entry):
        if isinstance(entry, dict) and 'ros__parameters' in entry:
            if isinstance(entry['ros__parameters'], dict):
                return
        elif isinstance(entry, dict) and entry:
            for key, value in entry.items():
                check(f'{name}/{key}', value)
            return
        raise FlappingInputError(
            f'{path}: entry {name!r} must be a mapping with a "ros__parameters" mapping, '
            f'e.g. "/**/{node_name}: {{ros__parameters: {{re_f: 1000.0}}}}"')

    for top, entry in load_yaml_mapping(path).items():
        check(str(top), entry)
