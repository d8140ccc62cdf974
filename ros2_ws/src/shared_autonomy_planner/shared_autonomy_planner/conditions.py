"""Experimental conditions C1..C5 as presets over three independent switches.

The paper's conditions differ in the seed of the solver (straight line or the human's
heuristic trajectory), whether the heuristic trajectory regularises the cost, and how the
contact modes are treated (free and contact-implicit, fixed to the human's, or binary
decision variables for a mixed-integer solver). Any combination of the switches can be
run; the presets are the named ones.
"""

from dataclasses import dataclass, replace
from enum import StrEnum

from shared_autonomy_planner.errors import InputError


class Seed(StrEnum):
    STRAIGHT = 'straight'
    HUMAN = 'human'


class Modes(StrEnum):
    FREE = 'free'
    FIXED = 'fixed'
    BINARY = 'binary'


@dataclass(frozen=True)
class Condition:
    """One point in the space of the three switches, with the preset name if it has one."""

    name: str
    seed: Seed
    regularise: bool
    modes: Modes

    def with_switches(self, seed=None, regularise=None, modes=None) -> 'Condition':
        """This condition with some switches overridden; the name records the change."""
        changed = replace(
            self,
            seed=Seed(seed) if seed is not None else self.seed,
            regularise=self.regularise if regularise is None else bool(regularise),
            modes=Modes(modes) if modes is not None else self.modes,
        )
        if changed == self:
            return self
        return replace(changed, name=describe(changed.seed, changed.regularise, changed.modes))


PRESETS = {
    'C1': Condition('C1', Seed.STRAIGHT, False, Modes.FREE),
    'C2': Condition('C2', Seed.HUMAN, False, Modes.FREE),
    'C3': Condition('C3', Seed.HUMAN, True, Modes.FREE),
    'C4': Condition('C4', Seed.HUMAN, False, Modes.FIXED),
    'C5': Condition('C5', Seed.STRAIGHT, False, Modes.BINARY),
}


def describe(seed, regularise, modes) -> str:
    """Name of a switch combination: the preset's name when it is one."""
    for preset in PRESETS.values():
        if (preset.seed, preset.regularise, preset.modes) == (seed, regularise, modes):
            return preset.name
    return f'seed={seed.value},reg={"on" if regularise else "off"},modes={modes.value}'


def condition_from_name(name, seed=None, regularise=None, modes=None) -> Condition:
    """The preset called ``name`` (C1..C5), with any switch overridden."""
    try:
        preset = PRESETS[str(name).upper()]
    except KeyError:
        raise InputError(f'unknown condition {name!r}: expected one of '
                         f'{", ".join(PRESETS)}') from None
    try:
        return preset.with_switches(seed=seed, regularise=regularise, modes=modes)
    except ValueError as error:
        raise InputError(f'bad condition switch: {error}') from None
