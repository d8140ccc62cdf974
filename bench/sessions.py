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


def session_note(session) -> dict:
    """The contents of ``session``'s session.yaml (a name under data/sessions): empty for
    the scripted fig4 sessions, which have none; InputError (one line) for a session that
    is neither or a note that is not a mapping."""
    note = SESSION_DIR / str(session) / 'session.yaml'
    if note.is_file():
        contents = yaml.safe_load(note.read_text()) or {}
        if not isinstance(contents, dict):
            raise InputError(f'{note}: not a mapping of session facts')
        return contents
    if session in SCRIPTED_SESSIONS:
        return {}
    known = sorted([*SCRIPTED_SESSIONS, *(p.parent.name for p in
                                          SESSION_DIR.glob('*/session.yaml'))])
    raise InputError(f'unknown session {session!r}; known: {", ".join(known)}')


def scenario_of(session) -> Path:
    """The scenario file ``session`` (a name under data/sessions) was recorded in: the
    ``scenario`` of its session.yaml (the keyboard sessions), fig4_channel for the scripted
    fig4_a and fig4_b; InputError (one line) for a session that is neither."""
    note = session_note(session)
    if session in SCRIPTED_SESSIONS and not note:
        return SCRIPTED_SESSIONS[session]
    named = note.get('scenario')
    if not isinstance(named, str) or not (REPO / named).is_file():
        raise InputError(f'{SESSION_DIR / str(session) / "session.yaml"}: scenario '
                         f'{named!r} is not a scenario file')
    return REPO / named
