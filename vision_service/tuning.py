"""What colour calibration may be told (`vision_service.calibration`): each field is a
``sqkf vision calibrate`` flag, its default shown in ``--help``. Kept apart from the
calibration itself, so the command line can list the flags without loading OpenCV."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Tuning"]


class Tuning(BaseModel):
    """What calibration may be told; every field has a ``sqkf vision calibrate`` flag."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    k: float = Field(1.2, gt=0, description="band half-width in σ (the thesis: 1.2)")
    dim: float = Field(0.35, gt=0, le=1, description="darkest light, as a fraction of the calibration frame's, "
                                                      "that a band must still hold in")
    white_balance: float = Field(0.1, ge=0, lt=1, description="white-balance error (blue against red) a band must "
                                                               "hold under, as a fraction")
    exposure: float = Field(0.4, ge=0, lt=1, description="exposure error a band must hold under, as a fraction")
    cast: float = Field(2.0, ge=0, description="hue units of margin beyond the shift those cause")
    guard: float = Field(2.0, ge=0, description="hue units kept clear between neighbouring bands")
    min_width: float = Field(3.0, ge=0, description="least band half-width, hue units")
    max_width: float = Field(16.0, gt=0, description="widest band half-width, hue units")
    s_min: int | None = Field(None, ge=0, le=255, description="saturation gate (default: from the markers)")
    v_min: int = Field(20, ge=0, le=255, description="value gate")
    c_min: int | None = Field(None, ge=0, le=255, description="chroma gate (default: above the background's)")
    balance: bool = Field(True, description="hold each frame's white balance to the background's at calibration")
    area_range: tuple[float, float] = Field((0.3, 2.2), description="accepted blob area, multiples of the "
                                                                     "calibrated one")
