"""Small helpers shared by CLI command modules (parsing lists, printing tables)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np


def parse_float_list(text: str, name: str) -> np.ndarray:
    """Parse ``"1,2.5,3"`` into a float64 array; the error names the option ``name``."""
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    if not items:
        raise ValueError(f"{name}: expected a comma-separated list of numbers, got {text!r}")
    try:
        return np.array([float(Fraction(t)) if "/" in t else float(t) for t in items], dtype=np.float64)
    except (ValueError, ZeroDivisionError) as exc:
        raise ValueError(f"{name}: expected numbers, got {text!r} ({exc})") from None
