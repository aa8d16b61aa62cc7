"""How every configuration file is read (a world's, a learner's, a marker file): one error line
that names the file, the line or the field, and what is valid, so a typo is found at once."""

from __future__ import annotations

import difflib
import json
import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

__all__ = ["read_config_file", "validation_message", "model_from_file"]


def read_config_file(path: str | Path, what: str) -> dict[str, Any]:
    """The object a JSON (or ``.toml``) file holds; a `ValueError` naming ``what`` and the file
    if it cannot be read, does not parse (with its line) or is not an object."""
    path = Path(path)
    where = f"{what} {path}"
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{where}: cannot read it ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}: not JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where}: not TOML ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object of fields ({{\"name\": value, ...}}), got a "
                         f"{type(data).__name__}")
    return data


def _field_error(error: Any, model: type[BaseModel]) -> str:
    loc = ".".join(str(p) for p in error["loc"]) or "(the object)"
    if error["type"] == "extra_forbidden":
        valid = sorted(model.model_fields)
        close = difflib.get_close_matches(str(error["loc"][-1]), valid, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown field {loc!r} ({hint}valid fields: {', '.join(valid)})"
    return f"{loc}: {error['msg']}"


def validation_message(exc: ValidationError, model: type[BaseModel]) -> str:
    """A pydantic error as one line: each bad field and why, an unknown one with the valid ones."""
    return "; ".join(_field_error(e, model) for e in exc.errors())


def model_from_file(path: str | Path, model: type[BaseModel], what: str,
                    overrides: dict[str, Any] | None = None) -> Any:
    """``model`` of the file's fields, then ``overrides``; every error names the file."""
    data = {**read_config_file(path, what), **(overrides or {})}
    try:
        return model(**data)
    except ValidationError as exc:
        raise ValueError(f"{what} {path}: {validation_message(exc, model)}") from None
