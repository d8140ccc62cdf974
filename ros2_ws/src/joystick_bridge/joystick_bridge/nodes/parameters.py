"""Declaring and reading node parameters once, with typed defaults and descriptors."""

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.parameter import Parameter

from joystick_bridge.errors import ParameterError

INTEGER_ARRAY = Parameter.Type.INTEGER_ARRAY
STRING_ARRAY = Parameter.Type.STRING_ARRAY


def declare(node, name, default, description):
    """Declare ``name`` with a typed default; return its value (override or default).

    An override of another type (``rate:=4`` for a double) is a ParameterError.
    """
    descriptor = ParameterDescriptor(description=description, read_only=True)
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        raise ParameterError(
            f'parameter {name} must be of type {type(default).__name__} '
            f'(for example {name}:={_example(default)})') from None


def declare_array(node, name, array_type, description):
    """Declare an array parameter whose default is empty; return its value as a tuple.

    ROS 2 cannot infer a type from an empty default, so the parameter is declared by
    type; left unset (or set to []) it reads as ().
    """
    descriptor = ParameterDescriptor(description=description, read_only=True)
    try:
        node.declare_parameter(name, array_type, descriptor)
    except InvalidParameterTypeException:
        raise ParameterError(f'parameter {name} must be a list of '
                             f'{"integers" if array_type == INTEGER_ARRAY else "strings"}') \
            from None
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return ()
    return tuple(value) if value is not None else ()


def _example(default):
    if isinstance(default, bool):
        return 'true'
    if isinstance(default, float):
        return f'{default:.1f}'
    return repr(default) if isinstance(default, str) else str(default)
