"""A colour class: a blob colour's hue statistics, gates, size and 4×4 hue template, as
calibration (`vision_service.calibration`) finds them and the tracker uses them, kept as JSON."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Sequence

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["ColourClass", "save_classes", "load_classes", "Region"]

Region = tuple[int, int, int, int]  # x, y, width, height in pixels


class ColourClass(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(min_length=1)
    mean: float = Field(ge=0, lt=256, description="hue, COLOR_BGR2HSV_FULL units")
    sigma: float = Field(ge=0)
    k: float = Field(1.2, gt=0, description="band half-width in σ (the thesis: mean ± 1.2σ)")
    min_width: float = Field(3.0, ge=0, description="least band half-width, hue units (σ of clean patches is tiny)")
    s_min: int = Field(60, ge=0, le=255, description="saturation gate: grey has no stable hue")
    v_min: int = Field(30, ge=0, le=255, description="value gate: black has no stable hue")
    linear_mean: float = Field(description="the thesis's plain mean of hue (wrong across red's wrap)")
    linear_sigma: float = Field(ge=0)
    template: tuple[tuple[int, int, int, int], ...] = Field(description="4×4 hue template")
    # set by `vision_service.calibration.calibrate_set` (issue #20); the defaults are the method as before
    band: float | None = Field(None, gt=0, description="calibrated band half-width, hue units (None: k·σ, ≥ min_width)")
    c_min: int = Field(0, ge=0, le=255, description="chroma gate: max − min of B, G, R (0: none)")
    area: float | None = Field(None, gt=0, description="the blob's area at calibration, pixels (None: no size limits)")
    area_range: tuple[float, float] = Field((0.3, 2.2), description="accepted blob area, as multiples of `area`")
    floor: tuple[float, float, float] | None = Field(None, description="the background's median B, G, R at "
                                                                       "calibration: each frame's white balance is "
                                                                       "brought back to it (None: not)")

    @property
    def half_width(self) -> float:
        return self.band if self.band is not None else max(self.k * self.sigma, self.min_width)


def save_classes(path: Path | str, classes: Sequence[ColourClass]) -> None:
    """Write atomically (a temporary file in the same directory, then rename)."""
    path = Path(path)
    data = json.dumps({"classes": [c.model_dump(mode="json") for c in classes]}, indent=2)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".part")
    with os.fdopen(fd, "w") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_classes(path: Path | str) -> list[ColourClass]:
    try:
        raw = json.loads(Path(path).read_text())
        return [ColourClass.model_validate(c) for c in raw["classes"]]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a colour calibration ({type(exc).__name__}: {exc})") from None
