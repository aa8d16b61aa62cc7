"""msgpack codec for the wire models: every payload carries its schema name and version,
so a receiver can refuse a message of the wrong type or version with a clear error.

The envelope is ``{"schema": name, "v": version, "data": fields}``. This sits on every
RPC's path, so it calls pydantic-core's validator and serializer directly and reuses a
per-thread msgpack packer; a field-less model (``Empty``) has one encoding, kept ready.
"""

from __future__ import annotations

import threading
from typing import Any, Collection, NamedTuple, TypeVar

import msgpack
from pydantic import ValidationError

from protocol.models import Message

__all__ = ["encode", "pack", "Packed", "decode", "decode_either", "decode_any", "DecodeError", "ENCODING", "peek_schema", "schemas"]

ENCODING = "application/msgpack"
M = TypeVar("M", bound=Message)


class DecodeError(ValueError):
    """A payload that is not a valid message of the expected schema and version."""


class _Spec(NamedTuple):
    name: str
    version: int
    serializer: Any
    validator: Any
    constant: tuple[bytes, Message] | None  # the encoding and instance of a field-less model


_SPECS: dict[type[Message], _Spec] = {}
_local = threading.local()


def _packer() -> msgpack.Packer:
    packer = getattr(_local, "packer", None)
    if packer is None:  # a Packer is not thread-safe: one per thread
        packer = _local.packer = msgpack.Packer(use_bin_type=True)
    return packer


def _spec(cls: type[Message]) -> _Spec:
    spec = _SPECS.get(cls)
    if spec is None:
        spec = _Spec(cls.__name__, cls.schema_version, cls.__pydantic_serializer__, cls.__pydantic_validator__, None)
        if not cls.model_fields:
            instance = cls()
            spec = spec._replace(constant=(_pack(spec, instance), instance))
        _SPECS[cls] = spec
    return spec


def _pack(spec: _Spec, message: Message) -> bytes:
    # python mode keeps tuples (packed as arrays); our field types need no JSON conversion
    return _packer().pack({"schema": spec.name, "v": spec.version, "data": spec.serializer.to_python(message)})


def encode(message: Message) -> bytes:
    """``{"schema": name, "v": version, "data": fields}`` as msgpack."""
    spec = _spec(type(message))
    return spec.constant[0] if spec.constant is not None else _pack(spec, message)


class Packed(NamedTuple):
    """A message as its fields in plain data (`pack`), for a process to publish and log as it is."""

    cls: type[Message]
    data: dict[str, Any]

    def message(self) -> Message:
        """The message a receiver decodes from it, validated."""
        return decode(pack(self.cls, self.data), self.cls)


def pack(cls: type[Message], data: dict[str, Any]) -> bytes:
    """The envelope of a ``cls`` message from its fields as plain data (nested models as dicts),
    with no model built and nothing validated: for what a process makes of its own numbers on
    its hot path. Every receiver validates it as it validates any message."""
    spec = _spec(cls)
    return _packer().pack({"schema": spec.name, "v": spec.version, "data": data})


MAX_PAYLOAD = 1 << 20  # 1 MiB: far above any message of ours (a TraceBatch of a busy 0.25 s is ~30 KiB)


def _envelope(payload: bytes) -> dict:
    if len(payload) > MAX_PAYLOAD:  # refused before parsing: an oversized message costs nothing
        raise DecodeError(f"payload is {len(payload)} bytes, over the {MAX_PAYLOAD} byte limit")
    try:
        env = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        raise DecodeError(f"payload is not msgpack ({why})") from None
    if not isinstance(env, dict) or not {"schema", "v", "data"} <= env.keys():
        raise DecodeError("payload is not a message envelope {schema, v, data}")
    return env


def peek_schema(payload: bytes) -> tuple[str, int]:
    """(schema name, version) of a payload without validating its data."""
    env = _envelope(payload)
    name, version = env["schema"], env["v"]
    if not isinstance(name, str):
        raise DecodeError(f"envelope: schema is {type(name).__name__}, not a name")
    if not isinstance(version, int) or isinstance(version, bool):
        raise DecodeError(f"envelope: v is {type(version).__name__}, not an integer version")
    return name, version


def decode(payload: bytes, expected: type[M]) -> M:
    """Validate ``payload`` as an ``expected`` message; raises `DecodeError` saying what is wrong."""
    spec = _spec(expected)
    if spec.constant is not None and payload == spec.constant[0]:
        return spec.constant[1]  # type: ignore[return-value]  # frozen, so one shared instance is safe
    env = _envelope(payload)
    if env["schema"] != spec.name:
        raise DecodeError(f"schema {env['schema']!r} where {spec.name!r} was expected")
    return _validated(env, spec)  # type: ignore[return-value]


def decode_either(payload: bytes, *expected: type[Message], ignore: Collection[str] = ()) -> Message | None:
    """Validate ``payload`` as whichever of ``expected`` its envelope names, unpacking it once
    (a key that carries several kinds of message, as the env's events do); None, unvalidated,
    for a schema named in ``ignore``."""
    env = _envelope(payload)
    name = env["schema"]
    for cls in expected:
        if cls.__name__ == name:
            return _validated(env, _spec(cls))
    if name in ignore:
        return None
    raise DecodeError(f"schema {name!r} where one of {', '.join(c.__name__ for c in expected)} was expected")


def _validated(env: dict, spec: _Spec) -> Message:
    if env["v"] != spec.version:
        raise DecodeError(f"{spec.name} version {env['v']} is not the supported version {spec.version}")
    try:
        return spec.validator.validate_python(env["data"])
    except ValidationError as exc:
        details = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or '(message)'}: {e['msg']}" for e in exc.errors())
        raise DecodeError(f"invalid {spec.name}: {details}") from None


_ALL: dict[str, type[Message]] = {}


def schemas() -> dict[str, type[Message]]:
    """Every wire model by schema name (for observers that take whatever is on the bus)."""
    if _ALL:
        return _ALL
    found = _ALL
    todo = list(Message.__subclasses__())
    while todo:
        cls = todo.pop()
        found[cls.__name__] = cls
        todo.extend(cls.__subclasses__())
    return found


def decode_any(payload: bytes) -> Message:
    """Decode a payload of any known schema, unpacking it once; `DecodeError` names what is wrong."""
    env = _envelope(payload)
    cls = schemas().get(env["schema"]) if isinstance(env["schema"], str) else None
    if cls is None:
        raise DecodeError(f"unknown schema {env['schema']!r}")
    return _validated(env, _spec(cls))
