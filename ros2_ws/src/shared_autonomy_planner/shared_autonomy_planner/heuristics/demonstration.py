"""The file format of a pushing demonstration x_H, u_H, z_H (a ``PushTrajectory``).

File format (``save_demonstration``): one JSON object, UTF-8, with
``format: "sa_push_demonstration"``, ``version: 1`` and one list per field, one entry per
sample: ``times`` in s from 0, ``pusher_xy`` and ``box_pose`` in m and rad in the table
frame, ``pusher_velocity`` in m/s, ``in_contact`` booleans, ``face`` -1..3 and ``mode``
0..3 (``ContactMode`` codes). Row ``i`` holds the state at ``times[i]`` and the pusher
velocity, contact, face and mode of the interval that starts there; the last row closes
the trajectory (zero velocity, no contact). ``in_contact`` repeats what ``mode`` says
(the file is read by tools that do not know the codes); forces are not stored.
"""

import json
import os
from pathlib import Path
import tempfile

import numpy as np

from shared_autonomy_planner.errors import InputError, SessionError
from shared_autonomy_planner.trajectories import PushTrajectory

FORMAT_NAME = 'sa_push_demonstration'
FORMAT_VERSION = 1
_FIELDS = ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'in_contact', 'face', 'mode')


def save_demonstration(demonstration: PushTrajectory, path) -> None:
    """Write the ``PushTrajectory`` ``demonstration`` to ``path`` in this module's format.

    The text goes to a temporary file beside ``path``, is flushed to the disk and then
    renamed onto ``path``: a full disk or a crash leaves either the whole file or none,
    never a half-written one. ``OSError`` when it cannot be written.
    """
    document = {'format': FORMAT_NAME, 'version': FORMAT_VERSION}
    for name in _FIELDS:
        document[name] = np.asarray(getattr(demonstration, name)).tolist()
    path = Path(path)
    descriptor, temporary = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp',
                                             dir=path.parent)
    try:
        with os.fdopen(descriptor, 'w') as stream:
            stream.write(json.dumps(document))
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def load_demonstration(path) -> PushTrajectory:
    """Read a demonstration file as a ``PushTrajectory``; ``SessionError`` with one line
    naming the file when it is unusable."""
    path = Path(path)
    if not path.is_file():
        raise SessionError(f'{path}: no such demonstration file')
    try:
        document = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SessionError(f'{path}: not a JSON demonstration file ({error})') from None
    if not isinstance(document, dict) or document.get('format') != FORMAT_NAME:
        raise SessionError(f'{path}: not a {FORMAT_NAME} file')
    if document.get('version') != FORMAT_VERSION:
        raise SessionError(f'{path}: unsupported demonstration version '
                           f'{document.get("version")!r}')
    missing = [name for name in _FIELDS if name not in document]
    if missing:
        raise SessionError(f'{path}: demonstration lacks field {missing[0]!r}')
    try:
        demonstration = PushTrajectory(
            times=document['times'], pusher_xy=document['pusher_xy'],
            box_pose=document['box_pose'], pusher_velocity=document['pusher_velocity'],
            face=document['face'], mode=document['mode'])
        in_contact = np.asarray(document['in_contact'], dtype=bool)
    except (InputError, TypeError, ValueError) as error:
        raise SessionError(f'{path}: malformed demonstration ({error})') from None
    if demonstration.times[0] != 0.0:
        raise SessionError(f'{path}: demonstration times must start at 0')
    if in_contact.shape != demonstration.mode.shape or np.any(
            in_contact != demonstration.in_contact):
        raise SessionError(f'{path}: demonstration in_contact, face and mode disagree')
    return demonstration
