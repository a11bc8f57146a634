"""Recover the messages of an MCAP bag whose writer died before closing it.

``BagWriter`` flushes complete chunks every second but writes the MCAP summary, footer and
``metadata.yaml`` only on close, so after a crash readers refuse the file. ``recover`` scans the
records that made it to disk (MCAP spec: magic, then ``opcode u8, length u64, body`` records;
schemas, channels and messages inside uncompressed chunks) and writes them to a new, complete
bag. ``armctl bag recover SRC -o DST`` runs it::

    from arm_tools.bag_recover import recover

    count = recover("crashed_bag", "rescued_bag")      # messages copied; storage="sqlite3" too
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from arm_tools.bag import BagWriter
from arm_tools.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x03, 0x04, 0x05, 0x06


class _Cursor:
    def __init__(self, data: bytes) -> None:
        self.data, self.pos = data, 0

    def take(self, fmt: str) -> Any:
        (value,) = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += struct.calcsize("<" + fmt)
        return value

    def string(self) -> str:
        n = self.take("I")
        text = self.data[self.pos : self.pos + n].decode()
        self.pos += n
        return text

    def string_map(self) -> dict[str, str]:
        end = self.pos + 4 + self.take("I")
        out = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


def _records(data: bytes) -> Iterator[tuple[int, bytes]]:
    """``(opcode, body)`` of each complete record; stops at the first truncated one."""
    pos = 0
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            return  # cut off by the crash
        yield opcode, data[pos + 9 : pos + 9 + length]
        pos += 9 + length


def _chunk_records(body: bytes) -> Iterator[tuple[int, bytes]]:
    cur = _Cursor(body)
    cur.take("Q"), cur.take("Q"), cur.take("Q"), cur.take("I")
    compression = cur.string()
    size = cur.take("Q")
    if compression:
        raise BagError(f"compressed chunks ({compression}) are not supported by recover")
    yield from _records(body[cur.pos : cur.pos + size])


def _qos_list(text: str) -> list[QoSProfile]:
    try:
        entries = yaml.safe_load(text) or []
    except yaml.YAMLError:
        return []
    out = []
    for entry in entries if isinstance(entries, list) else []:
        try:
            history = HistoryPolicy[str(entry.get("history", "keep_last")).upper()]
            out.append(
                QoSProfile(
                    history=history,
                    depth=int(entry.get("depth", 10)) or 10,
                    reliability=ReliabilityPolicy[str(entry.get("reliability")).upper()],
                    durability=DurabilityPolicy[str(entry.get("durability")).upper()],
                )
            )
        except (KeyError, ValueError, AttributeError):
            continue
    return out


def recover(src: str | Path, dst: str | Path, storage: str = "mcap") -> int:
    """Copy every readable message of the MCAP bag ``src`` into a new bag ``dst``; the count."""
    src = Path(src)
    files = sorted(src.glob("*.mcap")) if src.is_dir() else [src]
    if not files:
        raise FileNotFoundError(f"no .mcap file in {str(src)!r}")
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    count = 0
    with BagWriter(dst, storage=storage) as out:

        def handle(opcode: int, body: bytes) -> None:
            # A record damaged on disk (bad string, unknown schema or channel id, a type no
            # package defines) is skipped: the rest is still worth rescuing.
            with contextlib.suppress(struct.error, UnicodeDecodeError, KeyError, ValueError):
                _handle(opcode, body)

        def _handle(opcode: int, body: bytes) -> None:
            nonlocal count
            cur = _Cursor(body)
            if opcode == OP_SCHEMA:
                schema_id = cur.take("H")
                schemas[schema_id] = cur.string()
            elif opcode == OP_CHANNEL:
                channel_id, schema_id = cur.take("H"), cur.take("H")
                topic, _encoding = cur.string(), cur.string()
                metadata = cur.string_map()
                type_name = schemas[schema_id]
                channels[channel_id] = (topic, type_name)
                qos = _qos_list(metadata.get("offered_qos_profiles", ""))
                out.add_topic(topic, type_name, qos or None)
            elif opcode == OP_MESSAGE:
                channel_id, _seq = cur.take("H"), cur.take("I")
                log_time, _publish_time = cur.take("Q"), cur.take("Q")
                topic, _type_name = channels[channel_id]
                out.write(topic, log_time, body[cur.pos :])
                count += 1

        for path in files:
            data = path.read_bytes()
            if not data.startswith(MAGIC):
                raise BagError(f"{path} is not an MCAP file")
            for opcode, body in _records(data[len(MAGIC) :]):
                if opcode == OP_CHUNK:
                    for inner_op, inner in _chunk_records(body):
                        handle(inner_op, inner)
                else:
                    handle(opcode, body)
    return count
