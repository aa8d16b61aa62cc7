"""Colour calibration's front door (thesis §5.4.2): `calibrate` one colour from its sample
patches, the class kept as JSON (`save_classes`, `load_classes`). By default the class is
sized from the data as `vision_service.calibration` does for a set of colours (its band from
the noise at the darkest light and the hue shift casts cause, gates from the markers and
the background, its blob's area, the background's colour for the white-balance hold);
colours calibrated one by one may then overlap, and the tracker gives each hue to the
nearest colour. ``adaptive=False`` is the calibration as before issue #20."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from vision_service.calibration import calibrate_alone, calibrate_set
from vision_service.classes import ColourClass, Region, load_classes, save_classes
from vision_service.tuning import Tuning

__all__ = ["ColourClass", "calibrate", "save_classes", "load_classes", "Region"]


def calibrate(name: str, image_bgr: np.ndarray, regions: Sequence[Region], *, k: float = 1.2,
              s_min: int | None = None, v_min: int | None = None, adaptive: bool = True) -> ColourClass:
    """A colour class from sample patches of one blob colour."""
    if not adaptive:
        return calibrate_alone(name, image_bgr, regions, k=k, s_min=60 if s_min is None else s_min,
                               v_min=30 if v_min is None else v_min)
    tuning = Tuning(k=k, s_min=s_min, **({} if v_min is None else {"v_min": v_min}))
    return calibrate_set(image_bgr, {name: regions}, tuning)[0]
