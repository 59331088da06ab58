"""A first-order low-pass on a vector, stepped at the cycle's own time step.

y_k = α·y_{k−1} + (1 − α)·x_k with α = e^{−dt/τ}: the exact step of 1/(τs + 1) for an input held
over dt. It starts at the first input (no ramp from zero), caches α per dt (the cycle's dt rarely
changes), and passes the input through at τ = 0. The F/T wrench filter and the contact line's
filter are this one filter.
"""
from __future__ import annotations

import math

import numpy as np


class FirstOrderLowPass:
    """State: the last output (None until the first input). ``where`` names the user in errors."""

    def __init__(self, time_constant_s: float, where: str):
        self.time_constant_s = float(time_constant_s)
        self.where = where
        self.y: np.ndarray | None = None
        self._alpha_dt = math.nan
        self._alpha = 0.0

    def reset(self) -> None:
        self.y = None

    def update(self, x, dt_s: float) -> np.ndarray:
        """The filtered value after input ``x`` (array) held for ``dt_s`` (s, > 0)."""
        x = np.asarray(x, dtype=float)
        if not self.time_constant_s > 0.0:
            return x
        if dt_s != self._alpha_dt:
            if not dt_s > 0.0:
                raise ValueError(f"{self.where}: time step must be > 0 s, got {dt_s!r}")
            self._alpha = math.exp(-dt_s / self.time_constant_s)
            self._alpha_dt = dt_s
        if self.y is None:
            self.y = x.copy()
        else:
            self.y = self._alpha * self.y + (1.0 - self._alpha) * x
        return self.y
