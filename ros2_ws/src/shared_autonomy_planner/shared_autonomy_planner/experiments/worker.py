"""A solve process: runs calls sent by ``limits.SolveProcess`` one at a time.

Started as ``python -m shared_autonomy_planner.experiments.worker``. Each request on
stdin is a length-prefixed pickle ``(module, function, argument)``; the reply on the
original stdout is ``('ok', result)`` or ``('error', one-line text)``; a request with
function None only imports the module. Native solver
output written to stdout goes to stderr instead, so it cannot corrupt a reply. The
process exits when its parent does, or on the end of its input.
"""

import importlib
import os
import pickle
import signal
import struct
import sys
import threading
import time

HEADER = struct.Struct('!Q')


def read_frame(stream) -> bytes | None:
    """One length-prefixed frame from ``stream``, or None at the end of the input."""
    header = stream.read(HEADER.size)
    if len(header) < HEADER.size:
        return None
    size = HEADER.unpack(header)[0]
    payload = stream.read(size)
    if len(payload) < size:
        return None
    return payload


def write_frame(stream, payload: bytes) -> None:
    """Write ``payload`` as one length-prefixed frame and flush."""
    stream.write(HEADER.pack(len(payload)) + payload)
    stream.flush()


def _exit_with_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(0.5)


def main() -> int:
    """Serve calls until the input ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the study decides when a solve ends
    replies = os.fdopen(os.dup(1), 'wb')
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    requests = sys.stdin.buffer
    while True:
        frame = read_frame(requests)
        if frame is None:
            return 0
        module, function, argument = pickle.loads(frame)
        try:
            loaded = importlib.import_module(module)
            result = ('ok', None if function is None else getattr(loaded, function)(argument))
        except Exception as error:   # the caller records it as the solve's failure
            result = ('error', f'{type(error).__name__}: {error}'.splitlines()[0])
        write_frame(replies, pickle.dumps(result))


if __name__ == '__main__':
    sys.exit(main())
