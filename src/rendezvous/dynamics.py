"""Robot dynamics.

R1: discrete single integrator ``q(k+1) = q(k) + dt v(k)`` (Eq. 1 sampled at ``dt``).
A unicycle model (for the Robotarium) maps single-integrator velocities through a
look-ahead point; it plugs in here with the same ``step`` signature.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SingleIntegrator"]


class SingleIntegrator:
    """``q(k+1) = q(k) + dt v(k)`` (Eq. 1, R1)."""

    name = "single_integrator"

    def step(self, q: np.ndarray, v: np.ndarray, dt: float, out: np.ndarray) -> np.ndarray:
        np.multiply(v, dt, out=out)
        out += q
        return out
