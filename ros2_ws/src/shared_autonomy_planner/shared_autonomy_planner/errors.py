"""Typed errors of the core library.

Every error raised at a boundary (files, parameters, scenarios, sessions) is an
``InputError`` whose message is one line saying what was wrong; CLIs turn it into exit
code 2 and nodes into one warning.
"""


class InputError(ValueError):
    """Bad input at a boundary: a file, a scenario, a parameter, a message, a session."""


class ScenarioError(InputError):
    """A scenario file that is missing, malformed or describes an impossible problem."""


class SessionError(InputError):
    """A joystick session (bag or demonstration file) that cannot be used."""


class SolveError(RuntimeError):
    """A solve that could not produce a plan; carries the normalised solver statistics."""

    def __init__(self, message, stats=None):
        super().__init__(message)
        self.stats = stats
