"""Physical constants and unit conversions. SI everywhere inside the code (docs/physics.md §2)."""

from __future__ import annotations

import math

FT: float = 0.3048
"""One international foot [m] (exact)."""

G0: float = 9.80665
"""Standard gravity [m/s²]."""

DEG: float = math.pi / 180.0
"""One degree [rad]."""

LENGTH_UNITS: dict[str, float] = {"m": 1.0, "ft": FT}
"""Length units a config file may declare, and their size [m]."""
