"""Node parameters declared from each node's ``PARAMETERS`` table, read once at start-up.

A table maps a name to ``(default, description)``, or ``(default, description, type)`` for
an array whose empty default does not show its type. The table is the node's single
source: ``declare_all`` declares it (read-only, typed), ``--help`` prints it and the docs
are generated from it (``parameter_rows``). This package stands alone, so it keeps this
small helper of its own; it behaves as shared_autonomy_planner's nodes do: a wrong type
is one line and exit 2, an override the node does not declare is one warning naming it.
"""

from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.parameter import Parameter

from joystick_bridge.errors import ParameterError

INTEGER_ARRAY = 'integer_array'
STRING_ARRAY = 'string_array'
_BY_TYPE = {INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
            STRING_ARRAY: Parameter.Type.STRING_ARRAY}
_ROS_OWN = {'use_sim_time', 'start_type_description_service'}


@dataclass(frozen=True)
class ParameterRow:
    """A parameter as ``--help`` and the generated docs list it."""

    name: str
    default: object
    type: str          # bool, integer, double, string, integer_array, string_array
    description: str


def parameter_rows(table: dict) -> tuple[ParameterRow, ...]:
    """The table's parameters, in its order, each with its type spelled out."""
    return tuple(ParameterRow(name, entry[0], entry[2] if len(entry) == 3
                              else _kind(entry[0]), entry[1])
                 for name, entry in table.items())


def declare_all(node, table: dict) -> dict:
    """Declare the table's parameters on ``node``; ``{name: value}`` (arrays as tuples).

    A value of another type than the default's (``rate:=4`` for a double) is a
    ParameterError; a name given for the node but absent from the table is warned about.
    """
    values = {}
    for row in parameter_rows(table):
        descriptor = ParameterDescriptor(description=row.description, read_only=True)
        try:
            if row.type in _BY_TYPE:
                node.declare_parameter(row.name, _BY_TYPE[row.type], descriptor)
            else:
                node.declare_parameter(row.name, row.default, descriptor)
        except InvalidParameterTypeException:
            raise ParameterError(_type_message(row)) from None
        try:
            value = node.get_parameter(row.name).value
        except ParameterUninitializedException:
            value = None   # an array left unset
        values[row.name] = tuple(value or ()) if row.type in _BY_TYPE else value
    unknown = overridden(node) - set(table) - _ROS_OWN
    if unknown:
        node.get_logger().warning(
            f'unknown parameter(s) {", ".join(sorted(unknown))} ignored: {node.get_name()} '
            f'takes {", ".join(table)}')
    return values


def overridden(node) -> set[str]:
    """Names given for ``node`` on the command line or in a params file."""
    # rclpy has no public accessor for a node's overrides.
    return {name for name in getattr(node, '_parameter_overrides', {})
            if not name.startswith('qos_overrides.')}


def help_text(program: str, summary: str, table: dict) -> str:
    """Usage, the summary and every parameter with type, default and description."""
    rows = parameter_rows(table)
    width = max((len(row.name) for row in rows), default=0)
    out = [f'usage: {program} [-h] [--ros-args [-p NAME:=VALUE]... [--params-file FILE]]',
           '', summary.strip(), '', 'parameters (type = default):']
    for row in rows:
        out.append(f'  {row.name:<{width}}  {row.type} = {_literal(row.default)}')
        out.append(f'  {"":<{width}}  {row.description}')
    out += ['', 'and use_sim_time (bool = false), which every ROS 2 node takes.']
    return '\n'.join(out) + '\n'


def _kind(default):
    for kind, name in ((bool, 'bool'), (int, 'integer'), (float, 'double'), (str, 'string')):
        if isinstance(default, kind):
            return name
    raise TypeError(f'no parameter type for the default {default!r}')


def _type_message(row):
    if row.type in _BY_TYPE:
        items = 'integers' if row.type == INTEGER_ARRAY else 'strings'
        return f'parameter {row.name} must be a list of {items}'
    if row.type == 'double':
        example = f'{float(row.default):.1f}'
    elif row.type == 'string':
        example = repr(row.default)
    else:
        example = 'true' if row.type == 'bool' else str(row.default)
    return f'parameter {row.name} must be of type {type(row.default).__name__} ' \
        f'(for example {row.name}:={example})'


def _literal(value):
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return repr(value)
    return '[]' if isinstance(value, tuple | list) and not value else str(value)
