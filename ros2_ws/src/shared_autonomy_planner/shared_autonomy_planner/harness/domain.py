"""A DDS domain of one's own: claim a ROS_DOMAIN_ID no other live claimant holds.

Test sessions, demos and benchmarks that start whole node graphs must not hear each
other. Each claims a domain by holding an flock on that domain's lock file for the life
of its process; the kernel drops the lock when the process ends, however it ends.
"""

import fcntl
import os
from pathlib import Path

# Domain IDs 1..100 keep every participant's ports inside the Linux default range.
DOMAIN_IDS = range(1, 101)
LOCK_DIR = Path('/tmp/sa_domain_locks')
_held_locks = []


def claim_free_domain_id(lock_dir=LOCK_DIR):
    """Hold the lock of a free domain ID in 1..100 for this process; return the ID."""
    lock_dir = Path(lock_dir)
    lock_dir.mkdir(exist_ok=True)
    start = os.getpid() % len(DOMAIN_IDS)
    for offset in range(len(DOMAIN_IDS)):
        domain_id = DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)]
        handle = open(lock_dir / f'{domain_id}.lock', 'w')  # noqa: SIM115 - held open
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        _held_locks.append(handle)
        return domain_id
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..100 (locks in {lock_dir})')
