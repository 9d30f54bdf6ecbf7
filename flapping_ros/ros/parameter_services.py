"""A node's six parameter services (``~/set_parameters`` ...), answered by this package.

rclpy's own parameter service turns a request message into ``Parameter`` objects without
checking it: a ``ParameterValue.type`` that is not a known type id (10, 255) raises
``ValueError`` inside the executor and ends the node, a refused undeclared name is reported as
"Invalid access to undeclared parameter(s): []", and one ``set_parameters`` call with several
parameters is applied one parameter at a time, with the node's post-set callback run for each.
These services check every parameter message first (name, type id, the declared type) and
refuse a bad one with a one-line reason that names it; nothing that goes wrong in a request
reaches the executor (one log line instead). Each request runs inside ``request_scope()``
(a context manager given by the node), so the node can apply one request as one change.

The node is created with ``start_parameter_services=False`` and passes itself here; only public
rclpy API is used (``has_parameter``, ``describe_parameter``, ``set_parameters`` ...).
"""
from rcl_interfaces.msg import ListParametersResult, ParameterType, SetParametersResult
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    GetParameterTypes,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameters

from flapping_ros.ros.runtime import describe_exception

#: Names of the parameter type ids of rcl_interfaces/ParameterType.
TYPE_NAMES = {ParameterType.PARAMETER_NOT_SET: 'not set', ParameterType.PARAMETER_BOOL: 'bool',
              ParameterType.PARAMETER_INTEGER: 'integer', ParameterType.PARAMETER_DOUBLE: 'double',
              ParameterType.PARAMETER_STRING: 'string',
              ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
              ParameterType.PARAMETER_BOOL_ARRAY: 'bool array',
              ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
              ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
              ParameterType.PARAMETER_STRING_ARRAY: 'string array'}
#: A reason longer than this is cut (a reason never repeats a huge value).
MAX_REASON = 300
#: More parameters than this in one set request are refused (the node holds its rig still
#: while it applies one request, so a request must stay short).
MAX_PER_REQUEST = 100


def _short(text):
    text = ' '.join(str(text).split())
    return text if len(text) <= MAX_REASON else text[:MAX_REASON - 3] + '...'


def _refused(reason):
    return SetParametersResult(successful=False, reason=_short(reason))


class ParameterServices:
    """Serve ``node``'s parameters (see module docstring).

    ``request_scope`` is a zero-argument callable returning a context manager entered around
    each get/set request; ``accepts_integer`` names the double parameters that take integers.
    """

    def __init__(self, node, request_scope, accepts_integer=()):
        self._node = node
        self._scope = request_scope
        self._accepts_integer = frozenset(accepts_integer)
        for srv_type, name, callback in (
                (DescribeParameters, 'describe_parameters', self._describe),
                (GetParameters, 'get_parameters', self._get),
                (GetParameterTypes, 'get_parameter_types', self._get_types),
                (ListParameters, 'list_parameters', self._list),
                (SetParameters, 'set_parameters', self._set),
                (SetParametersAtomically, 'set_parameters_atomically', self._set_atomically)):
            node.create_service(srv_type, f'~/{name}', guarded(node, name, callback),
                                qos_profile=qos_profile_parameters)

    # --- checks -------------------------------------------------------------------------------
    def check(self, message):
        """A Parameter for a request's rcl_interfaces/Parameter, or a refusing result."""
        name, type_id = message.name, message.value.type
        if not name:
            return _refused('refused a parameter with an empty name')
        if not self._node.has_parameter(name):
            return _refused(f'unknown parameter {name!r}: {self._node.get_fully_qualified_name()} '
                            'has no such parameter (ros2 param list shows its parameters)')
        if type_id not in TYPE_NAMES:
            return _refused(f'{name}: unknown parameter type id {type_id} (rcl_interfaces/'
                            'ParameterType has 0..9)')
        descriptor = self._node.describe_parameter(name)
        allowed = {descriptor.type}
        if descriptor.type == ParameterType.PARAMETER_DOUBLE and name in self._accepts_integer:
            allowed.add(ParameterType.PARAMETER_INTEGER)
        if not descriptor.dynamic_typing and type_id not in allowed:
            return _refused(f'{name} must be a {TYPE_NAMES.get(descriptor.type, "?")}, got a '
                            f'{TYPE_NAMES[type_id]} value')
        try:
            return Parameter.from_parameter_msg(message)
        except Exception as error:   # (a value rclpy cannot convert)
            return _refused(f'{name}: {describe_exception(error, where=False)}')

    def _apply(self, parameters, atomically):
        try:
            if atomically:
                return [self._node.set_parameters_atomically(parameters)]
            return self._node.set_parameters(parameters)
        except Exception as error:   # rclpy's ParameterException family, or a bug of ours
            self._node.get_logger().error(
                f'setting {", ".join(p.name for p in parameters)} failed: '
                f'{describe_exception(error)}')
            return [_refused(f'{", ".join(p.name for p in parameters)}: '
                             f'{describe_exception(error, where=False)}')] * (
                1 if atomically else len(parameters))

    # --- services -------------------------------------------------------------------------
    def _too_many(self, request):
        if len(request.parameters) <= MAX_PER_REQUEST:
            return None
        return _refused(f'{len(request.parameters)} parameters in one request; at most '
                        f'{MAX_PER_REQUEST}')

    def _set(self, request, response):
        refused = self._too_many(request)
        if refused is not None:
            response.results = [refused] * len(request.parameters)
            return response
        with self._scope():
            for message in request.parameters:
                checked = self.check(message)
                if isinstance(checked, SetParametersResult):
                    response.results.append(checked)
                else:
                    response.results.extend(self._apply([checked], atomically=False))
        return response

    def _set_atomically(self, request, response):
        refused = self._too_many(request)
        if refused is not None:
            response.result = refused
            return response
        with self._scope():
            parameters = []
            for message in request.parameters:
                checked = self.check(message)
                if isinstance(checked, SetParametersResult):
                    response.result = checked
                    return response
                parameters.append(checked)
            if not parameters:
                response.result = _refused('no parameters in the request')
                return response
            response.result = self._apply(parameters, atomically=True)[0]
        return response

    def _declared(self, names):
        return all(name and self._node.has_parameter(name) for name in names)

    def _get(self, request, response):
        # As rclpy: values for all names, or none if any is not declared.
        if self._declared(request.names):
            with self._scope():
                response.values = [self._node.get_parameter(name).get_parameter_value()
                                   for name in request.names]
        return response

    def _get_types(self, request, response):
        if self._declared(request.names):
            response.types = [self._node.get_parameter_type(name) for name in request.names]
        return response

    def _describe(self, request, response):
        if self._declared(request.names):
            response.descriptors = self._node.describe_parameters(list(request.names))
        return response

    def _list(self, request, response):
        try:
            response.result = self._node.list_parameters(list(request.prefixes), request.depth)
        except (TypeError, ValueError):
            response.result = ListParametersResult()
        return response


def guarded(node, name, callback):
    """``callback`` for a service, subscription or timer: an exception in it is logged in one
    line (with where it was raised) and, for a service, the request is answered with the
    response as far as it got; it never reaches the executor, so nothing can end the node."""
    def serve(*args):
        try:
            return callback(*args)
        except Exception as error:
            node.get_logger().error(f'{name} callback failed: {describe_exception(error)}')
            return args[1] if len(args) == 2 else None   # (request, response): the response
    return serve
