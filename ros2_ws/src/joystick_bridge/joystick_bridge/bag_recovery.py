"""What a rosbag2 whose writer died still holds, read as ``ros2 bag reindex`` would.

A recorder killed (SIGKILL, power loss, a full disk) leaves a bag directory without
``metadata.yaml``, an mcap file without its summary and footer, or a sqlite3 file with a
write-ahead log. ``recover_messages`` reads every complete record of such a storage file:
the mcap records up to the first incomplete one (messages inside complete chunks
included), or the committed rows of the sqlite3 ``messages`` table. It returns them with
their topics and types, in log-time order.

The same file is ``joystick_bridge/bag_recovery.py`` (read by ``joy_replay``) and
``shared_autonomy_planner/bag_recovery.py`` (read by ``sa-plan --session``): neither
package may import the other, so each carries it, and tests/test_package_dependencies.py
fails unless the two are identical (docs/decisions/0012-one-bag-recovery-two-packages.md).
It imports nothing but the standard library.
"""

from dataclasses import dataclass
from pathlib import Path
import sqlite3
import struct

MCAP_MAGIC = b'\x89MCAP0\r\n'
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END, _FOOTER = 0x03, 0x04, 0x05, 0x06, 0x0F, 0x02


class RecoveryError(Exception):
    """The storage file holds nothing that can be recovered."""


@dataclass(frozen=True)
class RecoveredMessages:
    """The complete messages of a damaged storage file."""

    topics: dict              # topic -> message type ('package/msg/Name')
    messages: list            # (topic, log time ns, CDR bytes), in log-time order
    incomplete: bool          # the file ended inside a record (or without a footer)


def recover_messages(storage_file: Path) -> RecoveredMessages:
    """Every complete message of an ``.mcap`` or ``.db3`` file; RecoveryError if none."""
    storage_file = Path(storage_file)
    if storage_file.suffix == '.db3':
        return _recover_sqlite3(storage_file)
    if storage_file.suffix == '.mcap':
        return _recover_mcap(storage_file.read_bytes())
    raise RecoveryError(f'{storage_file} is neither an .mcap nor a .db3 file')


def _recover_sqlite3(path):
    try:
        connection = sqlite3.connect(f'file:{path}', uri=True)
        try:
            topics = dict(connection.execute('SELECT id, name FROM topics'))
            types = dict(connection.execute('SELECT name, type FROM topics'))
            rows = connection.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp').fetchall()
        finally:
            connection.close()
    except sqlite3.Error as error:
        raise RecoveryError(f'{path}: not a readable rosbag2 sqlite3 file ({error})') from None
    messages = [(topics[topic_id], int(stamp), bytes(data)) for topic_id, stamp, data in rows
                if topic_id in topics]
    return RecoveredMessages(types, messages, incomplete=True)


def _recover_mcap(data):
    if not data.startswith(MCAP_MAGIC):
        raise RecoveryError('not an mcap file (no magic bytes)' if data
                            else 'the mcap file is empty')
    schemas, channels, messages = {}, {}, []
    complete = _scan(data, len(MCAP_MAGIC), schemas, channels, messages)
    topics = {topic: schemas.get(schema_id, '') for topic, schema_id in channels.values()}
    named = [(channels[cid][0], stamp, payload) for cid, stamp, payload in messages
             if cid in channels]
    named.sort(key=lambda item: item[1])
    return RecoveredMessages(topics, named, incomplete=not complete)


def _scan(data, position, schemas, channels, messages):
    """Read records from ``position``; True when the footer was reached."""
    end = len(data)
    while position + 9 <= end:
        opcode = data[position]
        (length,) = struct.unpack_from('<Q', data, position + 1)
        start, position = position + 9, position + 9 + length
        if position > end:
            return False
        if opcode == _SCHEMA:
            schema_id, = struct.unpack_from('<H', data, start)
            name, _ = _string(data, start + 2)
            schemas[schema_id] = name
        elif opcode == _CHANNEL:
            channel_id, schema_id = struct.unpack_from('<HH', data, start)
            topic, _ = _string(data, start + 4)
            channels[channel_id] = (topic, schema_id)
        elif opcode == _MESSAGE:
            channel_id, _, log_time, _ = struct.unpack_from('<HIQQ', data, start)
            messages.append((channel_id, log_time, bytes(data[start + 22:position])))
        elif opcode == _CHUNK:
            compression, records_at = _string(data, start + 28)
            if compression == '':
                records_at += 8
                _scan(data[records_at:position], 0, schemas, channels, messages)
        elif opcode in (_DATA_END, _FOOTER):
            return True
    return False


def _string(data, position):
    (length,) = struct.unpack_from('<I', data, position)
    start = position + 4
    return bytes(data[start:start + length]).decode('utf-8', 'replace'), start + length
