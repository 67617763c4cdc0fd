"""Bit-rock torque, Eq. 14 (docs/MODEL.md 3.7)."""
from __future__ import annotations

import math

from ._jit import kernel


@kernel
def bit_torque(w: float, wob: float, b0: float, b1: float, b2: float, b3: float) -> float:
    """T_bit = WOB b0 (tanh(b1 w) + b2 w / (1 + b3 w^2)) [N m] at bit speed ``w`` [rad/s], WOB [N].

    Odd in w: a bit turning backward is resisted in the other direction; tanh regularises the sign at w = 0.
    """
    return wob * b0 * (math.tanh(b1 * w) + b2 * w / (1.0 + b3 * w * w))
