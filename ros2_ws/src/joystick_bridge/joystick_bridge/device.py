"""Opening and reading a Linux joystick device (/dev/input/js*), or a FIFO standing in.

A character device must answer the joystick API's JSIOCGVERSION ioctl; a FIFO fed with
js_event records is accepted as the stand-in that tests and benchmarks use (there is no
joystick on the machines this runs on in CI). Anything else is not a joystick.
"""

import errno
import fcntl
import os
from pathlib import Path
import stat
import struct

from joystick_bridge.errors import DeviceError, DeviceUnavailableError

# ioctl request numbers of linux/joystick.h: _IOR('j', nr, type).
_JSIOCGVERSION = 0x80046A01
_JSIOCGAXES = 0x80016A11
_JSIOCGBUTTONS = 0x80016A12
_JSIOCGNAME_LENGTH = 128
_JSIOCGNAME = 0x80006A13 | (_JSIOCGNAME_LENGTH << 16)
_READ_SIZE = 64 * 8  # up to 64 events per read
# Errors of read() that mean the device went away (unplugged, driver unbound).
_GONE_ERRNOS = (errno.ENODEV, errno.EIO, errno.ENXIO)


class DeviceDisconnectedError(Exception):
    """The open device stopped delivering events (unplugged, or the FIFO writer closed)."""


def check_joystick_path(path) -> None:
    """Raise DeviceError when ``path`` exists and is not a joystick; absent paths pass.

    A character device is opened once to ask the driver (a device that cannot be opened
    now, for lack of permission, passes: it is retried like an absent one).
    """
    _check_file_type(path)
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if stat.S_ISCHR(mode):
        try:
            JoystickDevice.open(path).close()
        except DeviceUnavailableError:
            pass


def _check_file_type(path):
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as error:
        raise DeviceUnavailableError(
            f'cannot stat joystick device {path}: {error.strerror}') from None
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return
    kind = 'a directory' if stat.S_ISDIR(mode) else 'a regular file' if stat.S_ISREG(mode) \
        else 'not a character device'
    raise DeviceError(f'{path} is {kind}, not a joystick device (/dev/input/js*)')


class JoystickDevice:
    """One open joystick: a non-blocking file descriptor plus what the driver reports."""

    def __init__(self, path, fd, name, axis_count, button_count):
        self.path = path
        self.fd = fd
        self.name = name  # driver's device name, '' for a FIFO
        self.axis_count = axis_count  # 0 when unknown (FIFO): learnt from events
        self.button_count = button_count

    @classmethod
    def open(cls, path) -> 'JoystickDevice':
        """Open ``path``; raise DeviceUnavailableError (absent, no permission) or DeviceError."""
        _check_file_type(path)
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        except FileNotFoundError:
            raise DeviceUnavailableError(f'joystick device {path} does not exist') from None
        except OSError as error:
            raise DeviceUnavailableError(f'cannot open joystick device {path}: {error.strerror}') \
                from None
        if stat.S_ISFIFO(os.fstat(fd).st_mode):
            return cls(path, fd, '', 0, 0)
        try:
            name, axes, buttons = _query_driver(fd)
        except OSError:
            os.close(fd)
            raise DeviceError(
                f'{path} is a character device that does not answer the joystick API '
                '(JSIOCGVERSION); use a /dev/input/js* device') from None
        return cls(path, fd, name, axes, buttons)

    def read(self) -> bytes:
        """Bytes available now (b'' when none); raise DeviceDisconnectedError when it is gone."""
        try:
            data = os.read(self.fd, _READ_SIZE)
        except BlockingIOError:
            return b''
        except OSError as error:
            if error.errno in _GONE_ERRNOS:
                raise DeviceDisconnectedError(error.strerror) from None
            raise
        if not data:
            raise DeviceDisconnectedError('end of file')
        return data

    def close(self) -> None:
        """Close the device file; calling it again does nothing."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def find_joystick_by_name(name: str, directory: str = '/dev/input') -> str | None:
    """The first ``js*`` device in ``directory`` whose driver name is ``name``, or None.

    As joy_linux's ``dev_name``: each device that opens is asked its name (JSIOCGNAME);
    devices that cannot be opened or do not answer are passed over.
    """
    for path in sorted(Path(directory).glob('js*')):
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        except OSError:
            continue
        try:
            if stat.S_ISCHR(os.fstat(fd).st_mode) and _query_driver(fd)[0] == name:
                return str(path)
        except OSError:
            continue
        finally:
            os.close(fd)
    return None


def _query_driver(fd):
    """Name, axis and button counts from the joystick ioctls; OSError if not a joystick."""
    fcntl.ioctl(fd, _JSIOCGVERSION, struct.pack('I', 0))
    axes = struct.unpack('B', fcntl.ioctl(fd, _JSIOCGAXES, b'\0'))[0]
    buttons = struct.unpack('B', fcntl.ioctl(fd, _JSIOCGBUTTONS, b'\0'))[0]
    raw_name = fcntl.ioctl(fd, _JSIOCGNAME, b'\0' * _JSIOCGNAME_LENGTH)
    return raw_name.split(b'\0', 1)[0].decode(errors='replace'), axes, buttons
