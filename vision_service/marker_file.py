"""A lab's markers as data: which colour each object carries in front and behind, how far
apart, and how big the object is (thesis §5.4: every tracked object carries two blobs a
known distance apart). JSON or TOML, by the file's extension:

    {"objects": [{"name": "box", "front": "coral", "back": "amber", "spacing": 50, "size": [120, 80]},
                 {"name": "robot/0", "front": "olive", "back": "jade", "spacing": 30}]}

Colour names are the user's own; ``sqkf vision calibrate`` learns each from patches named
the same.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from protocol.config_files import read_config_file, validation_message
from vision_service.markers import MarkedObject
from vision_service.tracker import MAX_CLASSES

__all__ = ["MarkerSpec", "MarkerFile", "load_markers", "marker_colours"]


class MarkerSpec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1, description="'box', or 'robot/<id>' for a robot the env knows")
    front: str = Field(min_length=1)
    back: str = Field(min_length=1)
    spacing: float = Field(gt=0, description="world units between the blob centres")
    tolerance: float = Field(0.2, gt=0, lt=1, description="accepted relative spacing error")
    size: tuple[float, float] | None = Field(None, description="length, width of the object, world units")

    @model_validator(mode="after")
    def _two_colours(self) -> "MarkerSpec":
        if self.front == self.back:
            raise ValueError(f"{self.name}: front and back must differ, or its heading cannot be told")
        return self


class MarkerFile(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    objects: tuple[MarkerSpec, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _distinct(self) -> "MarkerFile":
        names = [o.name for o in self.objects]
        if len(set(names)) != len(names):
            raise ValueError(f"object names must be distinct, got {names}")
        colours = {c for o in self.objects for c in (o.front, o.back)}
        if len(colours) > MAX_CLASSES:
            raise ValueError(f"{len(colours)} colours: the tracker tells at most {MAX_CLASSES} apart")
        return self


def load_markers(path: Path | str) -> list[MarkedObject]:
    """The markers a file names; a `ValueError` that names the file and the field if it is wrong."""
    path = Path(path)
    raw = read_config_file(path, "marker file")
    try:
        spec = MarkerFile.model_validate(raw)
    except ValidationError as exc:
        raise ValueError(f"{path}: {validation_message(exc, MarkerFile)}") from None
    return [MarkedObject(o.name, o.front, o.back, o.spacing, o.tolerance) for o in spec.objects]


def marker_colours(markers: list[MarkedObject]) -> list[str]:
    """Every colour the markers use, in order of first use."""
    return list(dict.fromkeys(c for m in markers for c in (m.front, m.back)))
