"""The wire models as JSON and JSON Schema, the form Foxglove, Lichtblick and other
robotics viewers read (message encoding ``json``, schema encoding ``jsonschema``).

The schema describes a message's fields exactly: every field is required (a message is
always written whole), unknown fields are refused, and nested models are written in place
rather than as ``$ref``s, so a viewer without a reference resolver sees every field.
"""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any, NamedTuple

from protocol.codec import DecodeError, schemas
from protocol.models import Message

__all__ = ["SCHEMA_PREFIX", "JsonChannel", "json_channel", "json_schema", "json_schema_bytes", "to_json", "from_json",
           "model_of"]

SCHEMA_PREFIX = "sqkf."  # schema names as "sqkf.StepEvent", beside Foxglove's "foxglove.SceneUpdate"


def _inline(node: Any, defs: dict[str, Any]) -> Any:
    if isinstance(node, dict):
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            return _inline(defs[ref.removeprefix("#/$defs/")], defs)  # our models are not recursive
        out = {k: _inline(v, defs) for k, v in node.items() if k != "$defs"}
        if out.get("type") == "object" and "properties" in out:
            out["required"] = list(out["properties"])
        return out
    if isinstance(node, list):
        return [_inline(v, defs) for v in node]
    return node


@lru_cache(maxsize=None)
def _schema_text(cls: type[Message]) -> str:
    raw = cls.model_json_schema(mode="serialization")
    schema = _inline(raw, raw.get("$defs", {}))
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = SCHEMA_PREFIX + cls.__name__
    return json.dumps(schema, sort_keys=True)


def json_schema(cls: type[Message]) -> dict[str, Any]:
    """The JSON Schema that a `to_json` of ``cls`` matches exactly."""
    return json.loads(_schema_text(cls))


def json_schema_bytes(cls: type[Message]) -> bytes:
    return _schema_text(cls).encode()


class JsonChannel(NamedTuple):
    """Where a wire message of one type on one key goes, in a recording and in a live view:
    its topic ``<key>/<Model>``, its schema, and the metadata that keeps the wire key."""

    topic: str
    schema_name: str
    schema: bytes
    metadata: dict[str, str]


def json_channel(key: str, cls: type[Message]) -> JsonChannel:
    return JsonChannel(f"{key}/{cls.__name__}", SCHEMA_PREFIX + cls.__name__, json_schema_bytes(cls),
                       {"key": key, "schema_version": str(cls.schema_version)})


def to_json(message: Message) -> bytes:
    """A message's fields as compact JSON (no envelope: the channel's schema names the type)."""
    return message.__pydantic_serializer__.to_json(message)


def model_of(schema_name: str) -> type[Message]:
    """The model a recorded schema name (``sqkf.StepEvent`` or plain ``StepEvent``) stands for."""
    cls = schemas().get(schema_name.removeprefix(SCHEMA_PREFIX))
    if cls is None:
        raise DecodeError(f"unknown schema {schema_name!r}")
    return cls


def from_json(schema_name: str, data: bytes) -> Message:
    """Validate JSON written by `to_json` back into its model; `DecodeError` says what is wrong."""
    cls = model_of(schema_name)
    try:
        return cls.model_validate_json(data)
    except ValueError as exc:
        raise DecodeError(f"invalid {cls.__name__} JSON: {exc}") from None
