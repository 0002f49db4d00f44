"""Kinematic bicycle models, in larl's axes (x along the road, y to the right, ψ toward +y).

State ``(x, y, v, ψ)`` [m, m, m/s, rad], input ``(a, δ)`` [m/s², rad].

- ``bicycle-cog``: reference point at the centre of mass, slip angle β = atan(tan δ / 2):
  ẋ = v cos(ψ + β), ẏ = v sin(ψ + β), ψ̇ = v sin β / (L/2), v̇ = a. This is what highway-env's
  ``Vehicle.step`` integrates, and what the SUMO adapter integrates for the ego.
- ``bicycle-rear``: the paper's Eq. (kinematic), reference point at the rear axle:
  ẋ = v cos ψ, ẏ = v sin ψ, ψ̇ = v tan δ / L, v̇ = a.

``derivative`` works on floats/numpy and on CasADi symbols (pass ``lib=casadi``).
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np


def slip_angle(delta, lib: ModuleType = math):
    """β = atan(tan δ / 2) [rad], the centre-of-mass bicycle's slip angle for steering δ [rad] (floats;
    ``lib=numpy`` or ``lib=casadi`` for arrays and symbols)."""
    atan = lib.arctan if lib is np else lib.atan
    return atan(lib.tan(delta) / 2.0)


def derivative(model: str, state, control, wheelbase: float, lib: ModuleType = np):
    """Continuous-time state derivative (ẋ, ẏ, v̇, ψ̇) of ``model``."""
    _, _, v, psi = state[0], state[1], state[2], state[3]
    a, delta = control[0], control[1]
    if model == "bicycle-cog":
        beta = slip_angle(delta, lib)
        return (v * lib.cos(psi + beta), v * lib.sin(psi + beta), a, v * lib.sin(beta) / (wheelbase / 2.0))
    if model == "bicycle-rear":
        return (v * lib.cos(psi), v * lib.sin(psi), a, v * lib.tan(delta) / wheelbase)
    raise ValueError(f"unknown vehicle model {model!r}")


def integrate(model: str, state: np.ndarray, control: tuple[float, float], dt: float, substeps: int,
              wheelbase: float) -> np.ndarray:
    """Explicit-Euler integration over ``dt`` [s] in ``substeps`` equal steps.

    With ``model="bicycle-cog"`` this reproduces highway-env's ``Vehicle.step`` sequence exactly
    (position and heading from the speed before the update, then the speed).
    """
    x = np.asarray(state, dtype=np.float64).copy()
    h = dt / substeps
    for _ in range(substeps):
        dx, dy, dv, dpsi = derivative(model, x, control, wheelbase)
        x += h * np.array([dx, dy, dv, dpsi])
    return x
