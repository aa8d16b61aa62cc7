"""msgpack codec for the wire models: every payload carries its schema name and version,
so a receiver can refuse a message of the wrong type or version with a clear error."""

from __future__ import annotations

from typing import TypeVar

import msgpack
from pydantic import ValidationError

from protocol.models import Message

__all__ = ["encode", "decode", "DecodeError", "ENCODING", "peek_schema"]

ENCODING = "application/msgpack"
M = TypeVar("M", bound=Message)


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected schema and version."""


def encode(message: Message) -> bytes:
    """``{"schema": name, "v": version, "data": fields}`` as msgpack."""
    return msgpack.packb({"schema": type(message).__name__, "v": type(message).schema_version,
                          "data": message.model_dump(mode="json")}, use_bin_type=True)


def _envelope(payload: bytes) -> dict:
    try:
        env = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(f"payload is not msgpack ({type(exc).__name__}: {exc})") from None
    if not isinstance(env, dict) or not {"schema", "v", "data"} <= env.keys():
        raise DecodeError("payload is not a message envelope {schema, v, data}")
    return env


def peek_schema(payload: bytes) -> tuple[str, int]:
    """(schema name, version) of a payload without validating its data."""
    env = _envelope(payload)
    return str(env["schema"]), int(env["v"])


def decode(payload: bytes, expected: type[M]) -> M:
    """Validate ``payload`` as an ``expected`` message; raises `DecodeError` saying what is wrong."""
    env = _envelope(payload)
    if env["schema"] != expected.__name__:
        raise DecodeError(f"schema {env['schema']!r} where {expected.__name__!r} was expected")
    if env["v"] != expected.schema_version:
        raise DecodeError(f"{expected.__name__} version {env['v']} is not the supported version "
                          f"{expected.schema_version}")
    try:
        return expected.model_validate(env["data"])
    except ValidationError as exc:
        details = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or '(message)'}: {e['msg']}" for e in exc.errors())
        raise DecodeError(f"invalid {expected.__name__}: {details}") from None
