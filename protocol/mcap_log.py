"""Recording to and replaying from MCAP, the robotics log format (mcap.dev).

Each message is stored exactly as it crossed the wire (the msgpack envelope), on a
channel named by its key expression, with its schema: the pydantic model's JSON Schema
under the model's name (schema encoding ``jsonschema``, message encoding ``msgpack``), so
``mcap info`` / ``mcap cat`` and other MCAP tools can list and read it. A payload that
does not decode is still recorded, on a schemaless channel. The file is written as
``FILE.part`` in small chunks and renamed when complete; after a crash the ``.part`` is
read as far as it goes (`read_log`), or ``mcap recover`` repairs it.
"""

from __future__ import annotations

import json
import os
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable, Iterator

from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from protocol.codec import DecodeError, peek_schema, schemas

__all__ = ["Recorder", "LoggedMessage", "RecordingError", "recording", "read_log", "replay", "MESSAGE_ENCODING"]

MESSAGE_ENCODING = "msgpack"
PROFILE = "sqkf"


@dataclass(frozen=True)
class LoggedMessage:
    key: str
    payload: bytes
    log_time_ns: int
    schema: str  # "" for a payload that did not decode


class Recorder:
    """Appends messages to an MCAP file (from any thread); use as a context manager (or call `close`)."""

    def __init__(self, path: Path | str, chunk_size: int = 64 * 1024, metadata: dict[str, str] | None = None) -> None:
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise ValueError(f"{self.path}: an MCAP recording must end in .mcap")
        self._part = self.path.with_name(self.path.name + ".part")
        self._file = open(self._part, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="sqkf")
        if metadata:
            self._writer.add_metadata("sqkf", dict(metadata))
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._sequence = 0
        self.count = 0
        self._closed = False
        self._lock = threading.Lock()

    def _schema_id(self, name: str) -> int:
        if name not in self._schemas:
            model = schemas()[name]
            self._schemas[name] = self._writer.register_schema(
                name=name, encoding="jsonschema", data=json.dumps(model.model_json_schema()).encode())
        return self._schemas[name]

    def _channel(self, key: str, schema: str) -> int:
        ch = self._channels.get((key, schema))
        if ch is None:
            schema_id = self._schema_id(schema) if schema else 0
            ch = self._channels[(key, schema)] = self._writer.register_channel(
                topic=key, message_encoding=MESSAGE_ENCODING, schema_id=schema_id)
        return ch

    def write(self, key: str, payload: bytes, log_time_ns: int | None = None) -> None:
        t = time.time_ns() if log_time_ns is None else log_time_ns
        try:
            name = peek_schema(payload)[0]
            if name not in schemas():
                name = ""
        except DecodeError:
            name = ""
        with self._lock:
            if self._closed:
                raise ValueError(f"{self.path}: the recording is closed")
            self._writer.add_message(self._channel(key, name), log_time=t, data=payload, publish_time=t,
                                     sequence=self._sequence)
            self._sequence += 1
            self.count += 1

    def close(self) -> None:
        """Finish the file (summary and index) and move it into place."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self._part, self.path)

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class RecordingError(ValueError):
    """A recording that is missing or cannot be read at all; the message says what to do."""


def recording(path: Path | str) -> Path:
    """``path`` if it is a recording; otherwise an error that names what is there instead (a
    ``.part`` left by a recorder that was killed before it closed its file)."""
    path = Path(path)
    if path.is_file():
        return path
    part = path.with_name(path.name + ".part")
    if part.is_file():
        raise RecordingError(f"{path}: not there, but {part} is: its recorder stopped before closing it (killed?). "
                             f"Read it as it is (`sqkf render {part}`), or repair it with `mcap recover`")
    raise RecordingError(f"{path}: no such recording")


def read_log(path: Path | str) -> Iterator[LoggedMessage]:
    """The messages of a recording in log-time order. A file cut short (a crash, a copy that
    stopped) is read up to where it ends, its records in file order; one that is not MCAP at
    all is a `RecordingError`."""
    path = recording(path)
    try:
        with open(path, "rb") as f:
            messages = list(_indexed(f))
    except (McapError, struct.error, ValueError, IndexError):
        messages = _salvaged(path)
    yield from messages


def _indexed(f: BinaryIO) -> Iterator[LoggedMessage]:
    reader = make_reader(f)
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        yield LoggedMessage(channel.topic, bytes(message.data), message.log_time, schema.name if schema else "")


def _salvaged(path: Path) -> list[LoggedMessage]:
    """Every whole message before the damage, by reading the records one by one."""
    out: list[LoggedMessage] = []
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.schema_id)
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, schema_id = channels[record.channel_id]
                    out.append(LoggedMessage(topic, bytes(record.data), record.log_time, schemas.get(schema_id, "")))
        except InvalidMagic:
            raise RecordingError(f"{path}: not an MCAP recording") from None
        except (McapError, struct.error, ValueError, IndexError, EOFError):
            pass  # the file ends mid-record: what came before stands
    return sorted(out, key=lambda m: m.log_time_ns)


def replay(messages: Iterator[LoggedMessage], publish: Callable[[str, bytes], None], speed: float = 1.0,
           rename: Callable[[str], str] = lambda k: k, sleep: Callable[[float], None] = time.sleep,
           clock: Callable[[], float] = time.monotonic) -> int:
    """Publish each message on its (renamed) key, keeping the recorded spacing divided by
    ``speed`` (``speed`` ≤ 0: as fast as possible). Returns the number published."""
    start_wall: float | None = None
    start_log = 0
    n = 0
    for m in messages:
        if start_wall is None:
            start_wall, start_log = clock(), m.log_time_ns
        if speed > 0:
            due = start_wall + (m.log_time_ns - start_log) / 1e9 / speed
            delay = due - clock()
            if delay > 0:
                sleep(delay)
        publish(rename(m.key), m.payload)
        n += 1
    return n
