"""Recording to and replaying from MCAP, the robotics log format (mcap.dev).

Format 2, the one written, is what Foxglove and Lichtblick open without plugins: each
message is its fields as JSON (message encoding ``json``) on a channel of its own type,
topic ``<key>/<Model>`` (so a key that carries several types, like the env's events, is a
topic per type), whose schema is the model's exact JSON Schema named ``sqkf.<Model>``
(`protocol.json_schema`); the channel's metadata keeps the wire key and schema version.
Observers may add derived channels (`Recorder.write_derived`: the Foxglove scene), which
reading skips. A payload that does not decode is kept as it came, on a schemaless
``msgpack`` channel. Format 1 (earlier recordings) stored the msgpack envelopes on
``msgpack`` channels; `read_log` reads both and yields wire payloads either way.

The file is written as ``FILE.part`` in small chunks and renamed when complete; after a
crash the ``.part`` is read as far as it goes (`read_log`), or ``mcap recover`` repairs it.
"""

from __future__ import annotations

import os
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Callable, Iterator

from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from protocol.codec import DecodeError, decode_any, encode
from protocol.json_schema import SCHEMA_PREFIX, from_json, json_channel, to_json
from protocol.models import Message as WireMessage

__all__ = ["Recorder", "LoggedMessage", "RecordingError", "SchemaRecord", "recording", "read_log", "read_metadata",
           "replay", "FORMAT"]

RAW_ENCODING = "msgpack"  # undecodable payloads, and every message of format 1
PROFILE = "sqkf"
FORMAT = "2"


@dataclass(frozen=True)
class LoggedMessage:
    key: str
    payload: bytes
    log_time_ns: int
    schema: str  # "" for a payload that did not decode


@dataclass(frozen=True)
class SchemaRecord:
    """An MCAP schema: its name, encoding and definition."""

    name: str
    encoding: str
    data: bytes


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
        self._writer.add_metadata("sqkf", {**(metadata or {}), "format": FORMAT})
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._sequence = 0
        self.count = 0
        self._closed = False
        self._lock = threading.Lock()

    def _schema_id(self, schema: SchemaRecord) -> int:
        if schema.name not in self._schemas:
            self._schemas[schema.name] = self._writer.register_schema(name=schema.name, encoding=schema.encoding,
                                                                      data=schema.data)
        return self._schemas[schema.name]

    def _channel(self, topic: str, schema: SchemaRecord | None, encoding: str, metadata: dict[str, str]) -> int:
        name = schema.name if schema else ""
        ch = self._channels.get((topic, name))
        if ch is None:
            schema_id = self._schema_id(schema) if schema else 0
            ch = self._channels[(topic, name)] = self._writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=schema_id, metadata=metadata)
        return ch

    def _add(self, topic: str, schema: SchemaRecord | None, encoding: str, metadata: dict[str, str], data: bytes,
             log_time_ns: int | None) -> None:
        t = time.time_ns() if log_time_ns is None else log_time_ns
        with self._lock:
            if self._closed:
                raise ValueError(f"{self.path}: the recording is closed")
            self._writer.add_message(self._channel(topic, schema, encoding, metadata), log_time=t, data=data,
                                     publish_time=t, sequence=self._sequence)
            self._sequence += 1
            self.count += 1

    def write(self, key: str, payload: bytes, log_time_ns: int | None = None) -> WireMessage | None:
        """Record a wire payload seen on ``key``; returns it decoded (None if it does not decode)."""
        try:
            message = decode_any(payload)
        except DecodeError:
            self._add(key, None, RAW_ENCODING, {"key": key}, payload, log_time_ns)
            return None
        ch = json_channel(key, type(message))
        self._add(ch.topic, SchemaRecord(ch.schema_name, "jsonschema", ch.schema), "json", ch.metadata,
                  to_json(message), log_time_ns)
        return message

    def write_derived(self, topic: str, schema: SchemaRecord, encoding: str, data: bytes,
                      log_time_ns: int | None = None) -> None:
        """Record a message that observers derived (not wire traffic: replay leaves it out)."""
        self._add(topic, schema, encoding, {"derived": "true"}, data, log_time_ns)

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


def _logged(channel: Channel, schema_name: str, data: bytes, log_time: int) -> LoggedMessage | None:
    """A recorded message as the wire payload it was; None for a derived channel."""
    key = channel.metadata.get("key", channel.topic)
    if channel.message_encoding == RAW_ENCODING:  # format 1, or a payload that did not decode
        return LoggedMessage(key, bytes(data), log_time, schema_name)
    if channel.message_encoding != "json" or not schema_name.startswith(SCHEMA_PREFIX):
        return None
    try:
        message = from_json(schema_name, data)
    except DecodeError:
        return LoggedMessage(key, bytes(data), log_time, "")  # an observer shows it as a bad message
    return LoggedMessage(key, encode(message), log_time, type(message).__name__)


def _indexed(f: BinaryIO) -> Iterator[LoggedMessage]:
    reader = make_reader(f)
    for schema, channel, message in reader.iter_messages(log_time_order=True):
        logged = _logged(channel, schema.name if schema else "", message.data, message.log_time)
        if logged is not None:
            yield logged


def _records(path: Path) -> Iterator[object]:
    """The records of a file one by one, up to where it ends or is damaged."""
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f, emit_chunks=False).records
        except InvalidMagic:
            raise RecordingError(f"{path}: not an MCAP recording") from None
        except (McapError, struct.error, ValueError, IndexError, EOFError):
            return  # the file ends mid-record: what came before stands


def _salvaged(path: Path) -> list[LoggedMessage]:
    """Every whole message before the damage, by reading the records one by one."""
    out: list[LoggedMessage] = []
    schemas: dict[int, str] = {}
    channels: dict[int, Channel] = {}
    for record in _records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message) and record.channel_id in channels:
            channel = channels[record.channel_id]
            logged = _logged(channel, schemas.get(channel.schema_id, ""), record.data, record.log_time)
            if logged is not None:
                out.append(logged)
    return sorted(out, key=lambda m: m.log_time_ns)


def read_metadata(path: Path | str) -> dict[str, str]:
    """The recorder's metadata (``world``, ``format``; empty for a file without any)."""
    for record in _records(recording(path)):
        if isinstance(record, Metadata) and record.name == PROFILE:
            return dict(record.metadata)
    return {}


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
