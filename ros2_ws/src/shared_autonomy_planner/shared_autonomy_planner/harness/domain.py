"""A DDS domain of one's own: claim a ROS_DOMAIN_ID no other live claimant holds.

Test sessions, demos and benchmarks that start whole node graphs must not hear each
other. Each claims a domain by holding an flock on that domain's lock file for the life
of its process; the kernel drops the lock when the process ends, however it ends.

The lock files live in a directory of the user's own (``sa_domain_locks-<uid>`` in the
temporary directory, mode 0700, refused if it is a link, someone else's, or writable by
others), and are opened without following links and without truncating, so that a link
planted in their place cannot make a claimant write to another file.
"""

import errno
import fcntl
import os
from pathlib import Path
import stat
import tempfile

# Domain IDs 1..100 keep every participant's ports inside the Linux default range.
DOMAIN_IDS = range(1, 101)
LOCK_DIR = Path(tempfile.gettempdir()) / f'sa_domain_locks-{os.getuid()}'
# Where checkouts before the per-user directory held their claims: still honoured (only
# read, never created or written), so that an older checkout running beside this one
# does not share a domain with it.
LEGACY_LOCK_DIR = Path(tempfile.gettempdir()) / 'sa_domain_locks'
_held_locks = []


def private_lock_dir(lock_dir: Path = LOCK_DIR) -> Path:
    """``lock_dir``, created 0700 if absent; ``PermissionError`` unless only we can write it."""
    lock_dir = Path(lock_dir)
    try:
        lock_dir.mkdir(mode=0o700)
    except FileExistsError:
        pass
    info = os.lstat(lock_dir)
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        raise PermissionError(f'{lock_dir} is not a directory (a link?): refusing to use it')
    if info.st_uid != os.getuid():
        raise PermissionError(f'{lock_dir} belongs to uid {info.st_uid}, not to us')
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise PermissionError(f'{lock_dir} is writable by others (mode '
                              f'{stat.S_IMODE(info.st_mode):o}): refusing to use it')
    return lock_dir


def open_lock_file(path: Path) -> int:
    """A descriptor of the lock file at ``path``: created 0600, never through a link."""
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise PermissionError(f'{path} is a symbolic link: refusing to open it') from None
        raise


def claim_free_domain_id(lock_dir: Path = LOCK_DIR) -> int:
    """Hold the lock of a free domain ID in 1..100 for this process; return the ID."""
    lock_dir = private_lock_dir(lock_dir)
    start = os.getpid() % len(DOMAIN_IDS)
    for offset in range(len(DOMAIN_IDS)):
        domain_id = DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)]
        if _held_elsewhere(LEGACY_LOCK_DIR / f'{domain_id}.lock'):
            continue
        descriptor = open_lock_file(lock_dir / f'{domain_id}.lock')
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(descriptor)
            continue
        _held_locks.append(descriptor)
        return domain_id
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..100 (locks in {lock_dir})')


def _held_elsewhere(path):
    """Whether another process holds an flock on the existing regular file ``path``."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):
            return False
        fcntl.flock(descriptor, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(descriptor)
    return False
