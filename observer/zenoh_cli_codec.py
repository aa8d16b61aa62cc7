"""A codec plugin for the independent ``zenoh-cli`` client (PyPI ``zenoh-cli``): with this
package installed, ``zenoh subscribe -k 'sqkf/default/**' --decoder sqkf`` prints our
messages as one-line JSON, and ``zenoh put --encoder sqkf`` sends one
(``{"schema": "RobotId", "data": {"robot_id": 0}}``), validated by the protocol's models.
Registered under the entry-point groups ``zenoh_cli.codecs.decoders`` / ``.encoders``."""

from __future__ import annotations

import json

from protocol.codec import DecodeError, decode_any, encode, schemas

__all__ = ["decode", "described", "encode_json"]


def described(value: bytes) -> dict:
    """A payload as ``{"schema", "v", "data"}``; one that does not decode says why."""
    try:
        message = decode_any(value)
    except DecodeError as exc:
        return {"error": str(exc), "bytes": len(value)}
    return {"schema": type(message).__name__, "v": type(message).schema_version,
            "data": message.model_dump(mode="json")}


def decode(key: str, value: bytes) -> str:
    """A payload as one line of JSON (`described`)."""
    return json.dumps(described(value), separators=(",", ":"))


def encode_json(key: str, value: str) -> bytes:
    """``{"schema": name, "data": {...}}`` text to a validated wire payload."""
    try:
        obj = json.loads(value)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    if not isinstance(obj, dict) or "schema" not in obj:
        raise ValueError('expected {"schema": name, "data": {...}}')
    cls = schemas().get(obj["schema"])
    if cls is None:
        raise ValueError(f"unknown schema {obj['schema']!r}")
    return encode(cls.model_validate(obj.get("data", {})))
