"""How the flow is driven: a constant body force, or a constant flow rate (spec "Driving").

Both drives are objects the time loop asks for the body force ``g`` of the next step and
tells the measured superficial velocity ``u`` after each step.

* :class:`ConstantForce`: ``g`` fixed (the validation cases: Poiseuille, Stokes arrays).
* :class:`ConstantRate`: a target superficial (Darcy) velocity ``U``; ``g`` is adjusted by a
  proportional-integral law in logarithmic form,

      d ln g_I / dt = e / t_c,      g = g_I clip(1 + k_p e, 1/4, 4),      e = (U - u) / U,

  with ``g_I`` the integral state (started at the force that gives ``U`` with the estimated
  permeability). The logarithmic form makes the loop gain independent of the permeability:
  at steady state ``g_I = nu U / K`` whatever ``K`` is, so the gain follows the deposits as
  they lower ``K`` (a linear PI tuned on ``K_init`` would be five times too slow at
  ``K_fin``), and ``g`` stays positive. ``k_p = 4``: the proportional part takes out the
  flow's fluctuations (the sloshing of a small cell, a burst of captures) within the
  relaxation time ``K / (nu phi)``, where ``k_p = 0.5`` left 1.6 % errors lasting a
  millisecond on the 150-particle test cell (0.9 % with 4). ``t_c`` (``drive_response_time``)
  defaults to the larger of 2 viscous relaxation times ``K / (nu phi)`` and 2 acoustic
  crossings ``L / c``:
  slower than both, so the loop does not excite the acoustic modes, and still hundreds of
  times faster than deposition (``~S / U``). The error fed to the integral is clipped to
  ``|e| <= 1`` and ``g`` to ``[g_min, g_max]`` with ``g_max = h (0.25 / dt)^2``, the
  body-force stability limit of the step (the applied force can never outrun ``dt``), or
  the configuration's smaller ``g_max`` (runs made from groups bound it by the density
  variation the sound speed allows); the integral does not wind up while ``g`` is clipped.

Each drive also knows the slowest time constant with which the driven flow settles,
``settling_time``, which steady mode's drift test extrapolates the window's trend with
(:mod:`worker.sph.steady`). Under the force it is the flow's viscous relaxation time
``K / (nu phi)`` with the a-priori K. Under the rate drive it is the slower pole of the loop
linearised about its set point on the plant ``t_p du/dt = g K / nu - u`` (``t_p`` that
relaxation time): the roots of ``t_p s^2 + (1 + k_p) s + 1 / t_c = 0``. The slower one is
near ``(1 + k_p) t_c`` (19 ms in the c = 0.2 cell of docs/sph-validation.md, "The rate
drive's tail", 31 ms on the Morris lattice at S/dx = 60): the proportional part leaves an error of
``1 / (1 + k_p)`` of the integral's, which the integral then removes at ``1 / t_c``.

The permeability is ``K = u mu / (rho0 g)`` with the force actually applied during the step
(spec (13)); the series carries ``g`` and the tracking error ``u / U - 1``. The drive's state
(``g_I``, the last applied ``g``) is part of the checkpoint, so restarts are bit for bit.
"""

from __future__ import annotations

import math

import numpy as np


class ConstantForce:
    """``g`` fixed for the whole run."""

    kind = "force"

    def __init__(self, g: float, relaxation_time: float = 0.0) -> None:
        self.g = float(g)
        self.target: float | None = None
        self.settling_time = float(relaxation_time)

    def update(self, u: float, dt: float) -> None:
        """Nothing to adjust."""

    def tracking_error(self, u: float) -> float:
        return float("nan")

    def state_array(self) -> np.ndarray:
        return np.array([self.g, self.g])

    def load(self, arr: np.ndarray) -> None:
        """The force is the configuration's; nothing to restore."""


class ConstantRate:
    """Holds the superficial velocity at ``target`` by adjusting ``g`` (logarithmic PI)."""

    kind = "rate"

    def __init__(self, target: float, g_start: float, response_time: float,
                 g_max: float, kp: float = 4.0, g_min_factor: float = 1e-3,
                 plant_time: float = 0.0) -> None:
        if not target > 0:
            raise ValueError("the target superficial velocity must be > 0")
        self.target = float(target)
        self.t_c = float(response_time)
        self.kp = float(kp)
        self.g_max = float(g_max)
        self.g_min = min(g_start, g_max) * g_min_factor
        self.g_int = min(max(float(g_start), self.g_min), self.g_max)
        self.g = self.g_int
        self.settling_time = closed_loop_slow_time(plant_time, self.t_c, self.kp)

    def update(self, u: float, dt: float) -> None:
        """Advance the integral by one step with the measured superficial velocity ``u``."""
        e = (self.target - u) / self.target
        e_int = min(max(e, -1.0), 1.0)
        g_int = self.g_int * math.exp(dt * e_int / self.t_c)
        # anti-windup: the integral does not run past the clip
        self.g_int = min(max(g_int, self.g_min), self.g_max)
        g = self.g_int * min(max(1.0 + self.kp * e, 0.25), 4.0)
        self.g = min(max(g, self.g_min), self.g_max)

    def tracking_error(self, u: float) -> float:
        return u / self.target - 1.0

    def state_array(self) -> np.ndarray:
        return np.array([self.g_int, self.g])

    def load(self, arr: np.ndarray) -> None:
        self.g_int, self.g = float(arr[0]), float(arr[1])


def closed_loop_slow_time(plant_time: float, response_time: float, kp: float) -> float:
    """The slower time constant of the log-PI loop about its set point (module text), for a
    first-order plant of time constant ``plant_time`` (0: a plant that follows ``g`` at once,
    ``(1 + kp) response_time``); ``2 plant_time / (1 + kp)`` where the poles are complex."""
    a = 1.0 + kp
    if plant_time <= 0.0:
        return a * response_time
    disc = a * a - 4.0 * plant_time / response_time
    if disc <= 0.0:
        return 2.0 * plant_time / a
    return 2.0 * plant_time / (a - math.sqrt(disc))
