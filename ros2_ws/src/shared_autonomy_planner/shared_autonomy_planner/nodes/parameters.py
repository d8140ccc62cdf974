"""Node parameters declared from one table: typed defaults, one-line errors, help and docs.

Every node module holds a ``PARAMETERS`` table, ``{name: (default, description)}`` (or
``(default, description, type)`` for an array whose default is empty, so that its type
cannot be read from the default). That table is the single source of the node's
parameters: ``declare_parameters`` declares them, ``--help`` prints them
(``help_text``) and the documentation is generated from them (``parameter_rows``).

String values of the form ``package://<package>/<path>`` name a file installed in a
package's share directory (as robot descriptions name their meshes); they are resolved
with ament_index_python when the parameter is read, so that the defaults work from any
working directory.
"""

from dataclasses import dataclass
from pathlib import Path

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.parameter import Parameter

from shared_autonomy_planner.errors import InputError

PACKAGE_URI = 'package://'
# The pushing scene the graph's nodes load unless told otherwise: one entry for all of
# them, so that they cannot start on different scenes.
DEFAULT_SCENARIO = 'package://shared_autonomy_planner/config/scenarios/fig4_channel.yaml'
SCENARIO_PARAMETER = (DEFAULT_SCENARIO, 'pushing scenario file (YAML)')
# Parameters every rclpy node declares itself; a params file may set them.
BUILTIN_PARAMETERS = ('use_sim_time', 'start_type_description_service')
_ARRAY_TYPES = {
    'bool_array': Parameter.Type.BOOL_ARRAY,
    'integer_array': Parameter.Type.INTEGER_ARRAY,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}


@dataclass(frozen=True)
class ParameterRow:
    """One row of a node's parameter table, as ``--help`` and the docs show it."""

    name: str
    default: object
    type: str          # bool, integer, double, string or <element>_array
    description: str


def parameter_rows(parameters: dict) -> tuple[ParameterRow, ...]:
    """The rows of a ``PARAMETERS`` table in declaration order (for ``--help`` and docs)."""
    rows = []
    for name, entry in parameters.items():
        default, description = entry[0], entry[1]
        kind = entry[2] if len(entry) > 2 else _type_name(default)
        rows.append(ParameterRow(name, default, kind, description))
    return tuple(rows)


def declare_parameters(node, parameters: dict) -> dict:
    """Declare every parameter of the table on ``node`` and return ``{name: value}``.

    An override of the wrong type is an ``InputError`` of one line; an override (from a
    params file or ``-p``) that the table does not declare gets one warning naming it;
    ``package://`` values are resolved to the installed file.
    """
    values = {}
    for row in parameter_rows(parameters):
        descriptor = ParameterDescriptor(description=row.description)
        try:
            if row.type in _ARRAY_TYPES and not row.default:
                node.declare_parameter(row.name, _ARRAY_TYPES[row.type], descriptor)
            else:
                node.declare_parameter(row.name, row.default, descriptor)
            value = node.get_parameter(row.name).value
        except InvalidParameterTypeException:
            raise InputError(f'parameter {row.name} must be of type {row.type} (for example '
                             f'{row.name}:={_example(row)})') from None
        except ParameterUninitializedException:
            value = ()   # an array declared by type and left unset
        values[row.name] = resolve_package_uri(value, row.name) if isinstance(value, str) \
            else value
    warn_undeclared_overrides(node, parameters)
    return values


def undeclared_overrides(node, parameters: dict) -> list[str]:
    """Names set for ``node`` (params file, ``-p``) that neither the table nor rclpy declare."""
    # rclpy keeps the node's overrides in this attribute; it has no public accessor.
    given = getattr(node, '_parameter_overrides', {}) or {}
    known = set(parameters) | set(BUILTIN_PARAMETERS)
    return sorted(name for name in given
                  if name not in known and not name.startswith('qos_overrides.'))


def warn_undeclared_overrides(node, parameters: dict) -> None:
    """One warning naming every override the node does not declare (a typo, say)."""
    unknown = undeclared_overrides(node, parameters)
    if unknown:
        node.get_logger().warning(
            f'ignoring parameter{"s" if len(unknown) > 1 else ""} {", ".join(unknown)}: '
            f'{node.get_name()} does not declare {"them" if len(unknown) > 1 else "it"} '
            f'(known: {", ".join(parameters)})')


def resolve_package_uri(text: str, name: str = 'path') -> str:
    """``package://<pkg>/<path>`` as the installed file's path; other strings unchanged."""
    if not text.startswith(PACKAGE_URI):
        return text
    package, _, relative = text[len(PACKAGE_URI):].partition('/')
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError):
        raise InputError(f'parameter {name}: {text}: package {package!r} is not installed '
                         '(is the workspace sourced?)') from None
    return str(Path(share) / relative)


def help_text(program: str, summary: str, parameters: dict) -> str:
    """What ``<program> --help`` prints: usage and every parameter with its default."""
    rows = parameter_rows(parameters)
    lines = [f'usage: {program} [--help] [--ros-args [-p NAME:=VALUE]... '
             '[--params-file FILE]]', '', summary.strip(), '', 'parameters (default):']
    width = max((len(row.name) for row in rows), default=0)
    for row in rows:
        lines.append(f'  {row.name:<{width}}  {row.type} = {_shown(row.default)}')
        lines.append(f'  {"":<{width}}  {row.description}')
    lines += ['', f'Every node also takes use_sim_time (bool = false). Example: {program} '
              f'--ros-args -p {rows[0].name if rows else "use_sim_time"}:=...']
    return '\n'.join(lines) + '\n'


def _type_name(default):
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'integer'
    if isinstance(default, float):
        return 'double'
    if isinstance(default, str):
        return 'string'
    if isinstance(default, list | tuple) and default:
        return _type_name(default[0]) + '_array'
    raise TypeError(f'cannot infer a parameter type from {default!r}: give it')


def _example(row):
    if row.type.endswith('_array'):
        element = {'bool': 'true', 'integer': '1', 'double': '1.0', 'string': 'a'}
        return f'[{element[row.type[:-len("_array")]]}]'
    if row.type == 'bool':
        return 'true'
    if row.type == 'double':
        return f'{float(row.default):.1f}'
    return repr(row.default) if row.type == 'string' else str(row.default)


def _shown(default):
    if isinstance(default, bool):
        return 'true' if default else 'false'
    if isinstance(default, str):
        return repr(default)
    if isinstance(default, list | tuple):
        return '[' + ', '.join(_shown(value) for value in default) + ']'
    return str(default)
