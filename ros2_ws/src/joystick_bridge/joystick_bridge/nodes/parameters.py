"""Declaring and reading node parameters once, with typed defaults and descriptors."""

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter


def declare(node, name, default, description):
    """Declare ``name`` with a typed default; return its value (override or default)."""
    descriptor = ParameterDescriptor(description=description, read_only=True)
    return node.declare_parameter(name, default, descriptor).value


def declare_array(node, name, array_type, description):
    """Declare an array parameter whose default is empty; return its value as a tuple.

    ROS 2 cannot infer a type from an empty default, so the parameter is declared by
    type; left unset (or set to []) it reads as ().
    """
    descriptor = ParameterDescriptor(description=description, read_only=True)
    node.declare_parameter(name, array_type, descriptor)
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return ()
    return tuple(value) if value is not None else ()


INTEGER_ARRAY = Parameter.Type.INTEGER_ARRAY
STRING_ARRAY = Parameter.Type.STRING_ARRAY
