"""Settings of a task: a frozen dataclass of sections, each a frozen dataclass of values.

Both tasks keep their settings this way (``problems/navigation/settings.py``,
``problems/pushing/settings.py``) and read overrides with ``settings_from_mapping``: a
mapping ``{section: {key: value}}``, every section and key optional. An unknown section or
key is an error, and so is a value of another kind than its default's: booleans stay
booleans, integers are non-negative integers, numbers are finite and non-negative (every
number of our settings is a weight, a tolerance, a length or a time), tuples of numbers
are non-empty lists of finite numbers, and a string declared with ``one_of`` takes only
its choices.
"""

from dataclasses import field, fields, replace
import math
from numbers import Real
from typing import TypeVar

from shared_autonomy_planner.errors import InputError

SettingsT = TypeVar('SettingsT')  # a settings dataclass of sections


def one_of(default: str | int, choices) -> str | int:
    """A string or integer setting (a dataclass field) that takes only ``choices``.

    The choices live in the field's metadata, so every reader of the settings
    (``settings_from_mapping``) refuses the same strings.
    """
    choices = tuple(choices)
    if default not in choices:
        raise ValueError(f'default {default!r} is not one of {choices}')
    return field(default=default, metadata={'choices': choices})


def settings_from_mapping(mapping: dict, base: SettingsT, where: str) -> SettingsT:
    """``base`` with the sections of ``mapping`` applied; ``InputError`` on anything else.

    ``where`` starts every error message (a file name, or what the mapping is).
    """
    if not isinstance(mapping, dict):
        raise InputError(f'{where}: expected a mapping of sections, got {mapping!r}')
    sections = {f.name for f in fields(base)}
    settings = base
    for section, values in mapping.items():
        if section not in sections:
            raise InputError(f'{where}: unknown section {section!r} (known: '
                             f'{", ".join(sorted(sections))})')
        if values is None:
            continue
        if not isinstance(values, dict):
            raise InputError(f'{where}: {section} must be a mapping of keys to values')
        current = getattr(settings, section)
        keys = {f.name: f for f in fields(current)}
        changes = {}
        for key, value in values.items():
            if key not in keys:
                raise InputError(f'{where}: unknown key {section}.{key}')
            allowed = keys[key].metadata.get('choices')
            changes[key] = _value_like(f'{where}: {section}.{key}', getattr(current, key),
                                       value, allowed)
        settings = replace(settings, **{section: replace(current, **changes)})
    return settings


def _value_like(where, default, value, allowed):
    """``value`` as the kind of ``default``, or ``InputError`` naming ``where``."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InputError(f'{where}: expected true or false, got {value!r}')
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f'{where}: expected a non-negative integer, got {value!r}')
        if allowed is not None and value not in allowed:
            raise InputError(f'{where}: expected one of {", ".join(map(str, allowed))}, '
                             f'got {value!r}')
        return value
    if isinstance(default, float):
        if not _is_number(value) or value < 0:
            raise InputError(f'{where}: expected a non-negative number, got {value!r}')
        return float(value)
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or not value \
                or not all(_is_number(item) for item in value):
            raise InputError(f'{where}: expected a list of numbers, got {value!r}')
        return tuple(float(item) for item in value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise InputError(f'{where}: expected a string, got {value!r}')
        if allowed is not None and value not in allowed:
            raise InputError(f'{where}: expected one of {", ".join(allowed)}, got {value!r}')
        return value
    raise InputError(f'{where}: cannot be set from a file')


def _is_number(value):
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
