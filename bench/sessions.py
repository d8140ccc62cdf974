"""The project's recorded sessions for the bench scripts: where they are and which
scenario each was recorded in."""

from pathlib import Path

import yaml

from shared_autonomy_planner.errors import InputError

REPO = Path(__file__).resolve().parents[1]
SESSION_DIR = REPO / 'data' / 'sessions'
FIG4_SCENARIO = REPO / 'config' / 'scenarios' / 'fig4_channel.yaml'
# the scripted sessions have no session.yaml: they are fig4's
SCRIPTED_SESSIONS = {'fig4_a': FIG4_SCENARIO, 'fig4_b': FIG4_SCENARIO}


def scenario_of(session) -> Path:
    """The scenario file ``session`` (a name under data/sessions) was recorded in: the
    ``scenario`` of its session.yaml (the keyboard sessions), fig4_channel for the scripted
    fig4_a and fig4_b; InputError (one line) for a session that is neither."""
    note = SESSION_DIR / str(session) / 'session.yaml'
    if note.is_file():
        named = (yaml.safe_load(note.read_text()) or {}).get('scenario')
        if not isinstance(named, str) or not (REPO / named).is_file():
            raise InputError(f'{note}: scenario {named!r} is not a scenario file')
        return REPO / named
    if session in SCRIPTED_SESSIONS:
        return SCRIPTED_SESSIONS[session]
    known = sorted([*SCRIPTED_SESSIONS, *(p.parent.name for p in
                                          SESSION_DIR.glob('*/session.yaml'))])
    raise InputError(f'unknown session {session!r}; known: {", ".join(known)}')
