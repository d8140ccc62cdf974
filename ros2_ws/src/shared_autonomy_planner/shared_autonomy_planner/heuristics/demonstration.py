"""The heuristic trajectory x_H, u_H, z_H of a pushing demonstration, and its file format.

File format (``save_demonstration``): one JSON object, UTF-8, with
``format: "sa_push_demonstration"``, ``version: 1`` and one list per field of
``Demonstration`` (``times`` in s, ``pusher_xy`` and ``box_pose`` in m and rad in the
table frame, ``pusher_velocity`` in m/s, ``in_contact`` booleans, ``face`` -1..3,
``mode`` 0..3), one entry per sample. Row ``i`` holds the state at ``times[i]`` and the
pusher velocity, contact, face and mode of the interval that starts there; the last row
closes the trajectory (zero velocity, no contact).
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path
import tempfile

import numpy as np

from shared_autonomy_planner.errors import SessionError

FORMAT_NAME = 'sa_push_demonstration'
FORMAT_VERSION = 1
MODE_NONE, MODE_STICK, MODE_SLIDE_POS, MODE_SLIDE_NEG = 0, 1, 2, 3


@dataclass(frozen=True)
class Demonstration:
    times: np.ndarray            # (N,) s, strictly increasing from 0
    pusher_xy: np.ndarray        # (N, 2) m
    box_pose: np.ndarray         # (N, 3) m, rad
    pusher_velocity: np.ndarray  # (N, 2) m/s over the interval starting at the row
    in_contact: np.ndarray       # (N,) bool
    face: np.ndarray             # (N,) int, -1 when not in contact
    mode: np.ndarray             # (N,) int: 0 none, 1 stick, 2 slide_pos, 3 slide_neg

    def __post_init__(self):
        count = len(self.times)
        shapes = {'times': (count,), 'pusher_xy': (count, 2), 'box_pose': (count, 3),
                  'pusher_velocity': (count, 2), 'in_contact': (count,), 'face': (count,),
                  'mode': (count,)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if np.shape(value) != shape:
                raise SessionError(f'demonstration {name} has shape {np.shape(value)}, '
                                   f'expected {shape}')
        if count < 2:
            raise SessionError(f'a demonstration needs at least 2 samples, got {count}')
        for name in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity'):
            if not np.all(np.isfinite(getattr(self, name))):
                raise SessionError(f'demonstration {name} holds NaN or infinite values')
        if self.times[0] != 0.0 or np.any(np.diff(self.times) <= 0.0):
            raise SessionError('demonstration times must start at 0 and increase strictly')
        if np.any((self.face < -1) | (self.face > 3)) or np.any((self.mode < 0)
                                                                  | (self.mode > 3)):
            raise SessionError('demonstration face must be in -1..3 and mode in 0..3')
        if np.any(self.in_contact != (self.face >= 0)) or np.any(
                self.in_contact != (self.mode > 0)):
            raise SessionError('demonstration in_contact, face and mode disagree')

    @property
    def duration(self):
        return float(self.times[-1])

    def resampled(self, knots):
        """``knots`` samples at uniform times from 0 to the end of the demonstration.

        States are interpolated linearly; the velocity of each new interval is the mean
        pusher velocity over it, so the samples obey ``p[i+1] = p[i] + u[i] dt``; contact,
        face and mode are those in force at the middle of the new interval.
        """
        if knots < 2:
            raise SessionError(f'cannot resample a demonstration to {knots} knots')
        times = np.linspace(0.0, self.duration, knots)
        pusher = np.column_stack([np.interp(times, self.times, self.pusher_xy[:, i])
                                  for i in range(2)])
        box = np.column_stack([np.interp(times, self.times, self.box_pose[:, i])
                               for i in range(3)])
        velocity = np.zeros((knots, 2))
        velocity[:-1] = np.diff(pusher, axis=0) / np.diff(times)[:, None]
        middles = 0.5 * (times[:-1] + times[1:])
        rows = np.searchsorted(self.times, middles, side='right') - 1
        face = np.full(knots, -1, dtype=int)
        mode = np.zeros(knots, dtype=int)
        face[:-1] = self.face[rows]
        mode[:-1] = self.mode[rows]
        return Demonstration(times=times, pusher_xy=pusher, box_pose=box,
                             pusher_velocity=velocity, in_contact=face >= 0, face=face,
                             mode=mode)

    def contact_phases(self):
        """Contact phases as ``(t_start, t_end, face)``: runs of intervals on one face."""
        phases = []
        row, count = 0, len(self.times)
        while row < count:
            face = int(self.face[row])
            if face < 0:
                row += 1
                continue
            end = row
            while end < count and self.face[end] == face:
                end += 1
            phases.append((float(self.times[row]), float(self.times[min(end, count - 1)]),
                           face))
            row = end
        return phases


def save_demonstration(demonstration, path):
    """Write ``demonstration`` to ``path`` in the JSON format of this module.

    The text goes to a temporary file beside ``path``, is flushed to the disk and then
    renamed onto ``path``: a full disk or a crash leaves either the whole file or none,
    never a half-written one. ``OSError`` when it cannot be written.
    """
    document = {'format': FORMAT_NAME, 'version': FORMAT_VERSION}
    for name in ('times', 'pusher_xy', 'box_pose', 'pusher_velocity', 'in_contact', 'face',
                 'mode'):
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


def load_demonstration(path):
    """Read a demonstration file; ``SessionError`` with one line when it is unusable."""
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
    try:
        return Demonstration(
            times=np.asarray(document['times'], dtype=float),
            pusher_xy=np.asarray(document['pusher_xy'], dtype=float),
            box_pose=np.asarray(document['box_pose'], dtype=float),
            pusher_velocity=np.asarray(document['pusher_velocity'], dtype=float),
            in_contact=np.asarray(document['in_contact'], dtype=bool),
            face=np.asarray(document['face'], dtype=int),
            mode=np.asarray(document['mode'], dtype=int))
    except KeyError as error:
        raise SessionError(f'{path}: demonstration lacks field {error}') from None
    except (TypeError, ValueError) as error:
        raise SessionError(f'{path}: malformed demonstration ({error})') from None
