"""§2.5's arbitrator (`learning.planning.arbitration`), compiled for the trainer's round loop
from the very source the robots run plainly."""

from __future__ import annotations

from kernels.jit import compile_together
from learning.planning import arbitration as _plain
from learning.planning.arbitration import A_MODE, A_STEP, LEARN, PLAN, new_arbitration

__all__ = ["detector_observe", "detector_reset", "arbitration_observe", "arbitration_reset", "new_arbitration",
           "A_MODE", "A_STEP", "LEARN", "PLAN"]

detector_observe, detector_reset, arbitration_observe, arbitration_reset = compile_together(
    _plain, "detector_observe", "detector_reset", "arbitration_observe", "arbitration_reset")
