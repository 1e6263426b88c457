"""Argument checks shared by the model functions, with messages that name the argument."""

from __future__ import annotations

import math


def require_positive(**values: float) -> None:
    """Raise ``ValueError`` naming the first argument that is not a finite number > 0."""
    for name, value in values.items():
        if not (isinstance(value, (int, float)) or hasattr(value, "__float__")):
            raise ValueError(f"{name} must be a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v) or v <= 0.0:
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
