"""Particle state and the explicit time step: midpoint (the default) or velocity Verlet
(what runs by groups use, ``worker/sph/similarity.py``).

``integrator = "verlet"`` (kick-drift-kick, one fused fluid pass per step; the accelerations
of the last pass are part of the state, ``State.ax, ay``)::

    v_{n+1/2}  = v_n + dt/2 a_n                                   (kick)
    x_{n+1}    = x_n + dt v_{n+1/2}                               (drift, periodic wrap, inflow)
    Drho, F_visc, DC = rates(x_{n+1}, v_{n+1/2}, rho_n, C_n)      (wall pass + fused pass,
                                                                   no pressure)
    rho_{n+1}  = rho_n + dt Drho
    a_{n+1}    = g + (F_visc - <grad P(rho_{n+1})>) / rho_{n+1}    (Neumann sweeps + pressure
                                                                   pass, the fused pass's L)
    v_{n+1}    = v_{n+1/2} + dt/2 a_{n+1};   C_{n+1} = C_n + dt DC   (kick)

Positions and density are drifted with the half-step velocity and the pressure gradient is
taken at the new density, so the pressure/density (acoustic) coupling is the symplectic
velocity Verlet one. As in the usual SPH velocity Verlet (Adami et al. 2012), the viscous
term sees ``v_{n+1/2}``: that keeps the viscous stability range of the explicit Euler step
(``|lambda dt| < 2``, the same as the midpoint scheme's), where a predicted ``v_{n+1}`` would
halve it; the lag is first order in ``dt`` for the viscous term only and vanishes in
steady flow. The fused pass evaluates everything at ``x_{n+1}, v_{n+1/2}`` but the pressure
gradient (the viscous force density ``F_visc = mu <lap u>``); the pressure pass after the
density drift reuses its renormalisation ``L`` (same positions) and forms the acceleration
with ``rho_{n+1}``, the expression the fused pass would evaluate there, so a step
costs one fused pass and a light gradient pass (before: a continuity pass, then the fused
pass again at the same positions and velocities).

``integrator = "midpoint"`` (two full rate evaluations per step)::

    D_n        = rates(x_n, v_n, rho_n, C_n)                   (wall pass + fluid pass)
    (.)_{n+1/2} = (.)_n + dt/2 D_n                              (predictor, positions with v_n)
    D_{n+1/2}  = rates(state_{n+1/2})
    v, rho, C  += dt D_{n+1/2};   x_{n+1} = x_n + dt v_{n+1/2}  (corrector)

Either way the step ends with particle shifting (keeps the particle distribution uniform:
the renormalised pressure gradient has no repulsion of its own and moving particles would
otherwise cluster), then the global fluid-volume constraint (rescales densities so that
sum m/rho is the fluid's fixed volume), then the deposition and re-entrainment rules. A
fluid particle that leaves through the outflow face re-enters carrying ``C_in``. Every
kernel writes per-particle outputs only, so the result is the same for any number of
threads; the neighbour list keeps neighbours in index order, so it does not matter when the
list was rebuilt: a restart from a checkpoint continues bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from worker.sph.config import SPHConfig, estimated_permeability
from worker.sph.deposition import (
    deposition_candidates,
    enclosed_fluid,
    relax_new_deposits,
    release_candidates,
    sealed_pockets,
)
from worker.sph.diagnostics import superficial_velocity
from worker.sph.drive import ConstantForce, ConstantRate
from worker.sph.geometry import Geometry, signed_distance, surface_normal
from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID
from worker.sph.neighbours import NeighbourList, entry, separation, wrap
from worker.sph.operators import add_pressure_gradient, density_gradient, fluid_rates
from worker.sph.volume_constraint import volume_correction
from worker.sph.wall_fit import (
    FIT_COLUMNS,
    PFIT_COLUMNS,
    wall_fit_apply,
    wall_fit_pressure,
    wall_fit_pressure_apply,
    wall_fit_velocity,
)
from worker.sph.walls import fluid_normals, wall_prepare, wall_pressure_sweep

#: Relative determinant below which the surface fit drops a term (wall_fit.solve_normal).
FIT_COND_MIN = 0.2
#: Wall particles shallower than this many dx use their own fit, deeper ones their neighbours'.
FIT_OWN_DEPTH = 1.0
WALL_FIT_PRESSURE = True
#: The sealed-pore check (a serial search over all fluid, about a quarter of a two-thread
#: step at the preset's size) runs at every this many applications of the deposition rules
#: once there are deposits, not at every one that makes new deposits: a sealed pocket drifts
#: over thousands of steps, and checking every 4 steps cost about 6 % of a run in region II.
SEAL_CHECK_EVERY = 25

STATE_ARRAYS = ("x", "y", "vx", "vy", "rho", "C", "P", "kind", "mass", "nsx", "nsy")
RATE_ARRAYS = ("ax", "ay")   # velocity Verlet only: accelerations of the last fluid pass
OPTIONAL_ARRAYS = RATE_ARRAYS + ("changed_at",)   # absent from older checkpoints


@dataclass
class State:
    """Everything that evolves; with the config it determines the rest of the run."""

    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    rho: np.ndarray
    C: np.ndarray
    P: np.ndarray
    kind: np.ndarray
    mass: np.ndarray
    nsx: np.ndarray          # stored solid normals (fallback of (10))
    nsy: np.ndarray
    step: int = 0
    ax: np.ndarray | None = None   # accelerations of the last pass (velocity Verlet)
    ay: np.ndarray | None = None
    changed_at: np.ndarray | None = None   # step of the last change of kind (-1: never)

    @classmethod
    def initial(cls, cfg: SPHConfig, geom: Geometry) -> State:
        n = geom.n_total
        nsx = np.zeros(n)
        nsy = np.zeros(n)
        for i in range(n):
            nsx[i], nsy[i] = surface_normal(geom.x[i], geom.y[i], geom.gtype, geom.gparams)
        return cls(x=geom.x.copy(), y=geom.y.copy(), vx=np.zeros(n), vy=np.zeros(n),
                   rho=np.full(n, cfg.rho0), C=np.zeros(n), P=np.zeros(n),
                   kind=geom.kind.copy(), mass=np.full(n, cfg.rho0 * geom.dx * geom.dx),
                   nsx=nsx, nsy=nsy, changed_at=np.full(n, -1, np.int64))

    def arrays(self) -> dict[str, np.ndarray]:
        """The evolving arrays (with ``ax, ay`` when the integrator keeps them)."""
        out = {k: getattr(self, k) for k in STATE_ARRAYS}
        for k in OPTIONAL_ARRAYS:
            if getattr(self, k) is not None:
                out[k] = getattr(self, k)
        return out


@njit(cache=True, parallel=True)
def _prepare(x, y, rho, kind, mass, P, rho0, c2, gtype, gp, vol, sd):
    n = x.size
    for i in prange(n):
        sd[i] = signed_distance(x[i], y[i], gtype, gp)
        if kind[i] == KIND_FLUID:
            vol[i] = mass[i] / rho[i]
            P[i] = c2 * (rho[i] - rho0)
        else:
            vol[i] = mass[i] / rho0


@njit(cache=True, parallel=True)
def _predict(x, y, vx, vy, rho, C, kind, ax, ay, drho, dC, hdt, Lx, Ly,
             xh, yh, vxh, vyh, rhoh, Ch):
    n = x.size
    for i in prange(n):
        if kind[i] == KIND_FLUID:
            xh[i] = wrap(x[i] + hdt * vx[i], Lx)
            yh[i] = wrap(y[i] + hdt * vy[i], Ly)
            vxh[i] = vx[i] + hdt * ax[i]
            vyh[i] = vy[i] + hdt * ay[i]
            rhoh[i] = rho[i] + hdt * drho[i]
            Ch[i] = C[i] + hdt * dC[i]
        else:
            xh[i] = x[i]
            yh[i] = y[i]
            vxh[i] = vx[i]     # zero but for a deposit still ramping to rest
            vyh[i] = vy[i]
            rhoh[i] = rho[i]
            Ch[i] = C[i]


@njit(cache=True, parallel=True)
def _correct(x, y, vx, vy, rho, C, P, kind, vxh, vyh, ax, ay, drho, dC, dt, Lx, Ly,
             gx, inject, C_in, rho0, c2):
    n = x.size
    inv_c2 = 1.0 / c2
    for i in prange(n):
        if kind[i] != KIND_FLUID:
            rho[i] = rho0 + P[i] * inv_c2
            continue
        xn = x[i] + dt * vxh[i]
        yn = y[i] + dt * vyh[i]
        crossed = (gx >= 0.0 and xn >= Lx) or (gx < 0.0 and xn < 0.0)
        x[i] = wrap(xn, Lx)
        y[i] = wrap(yn, Ly)
        vx[i] += dt * ax[i]
        vy[i] += dt * ay[i]
        rho[i] += dt * drho[i]
        if inject and crossed:
            C[i] = C_in
        else:
            C[i] += dt * dC[i]
        P[i] = c2 * (rho[i] - rho0)


@njit(cache=True, parallel=True)
def _kick_drift(x, y, vx, vy, C, kind, ax, ay, hdt, dt, Lx, Ly, gx, inject, C_in):
    """Velocity Verlet: half kick with the stored accelerations, then drift (wrap, inflow)."""
    n = x.size
    for i in prange(n):
        if kind[i] != KIND_FLUID:
            continue
        vx[i] += hdt * ax[i]
        vy[i] += hdt * ay[i]
        xn = x[i] + dt * vx[i]
        yn = y[i] + dt * vy[i]
        crossed = (gx >= 0.0 and xn >= Lx) or (gx < 0.0 and xn < 0.0)
        x[i] = wrap(xn, Lx)
        y[i] = wrap(yn, Ly)
        if inject and crossed:
            C[i] = C_in


@njit(cache=True, parallel=True)
def _drift_density(rho, P, kind, drho, dt, rho0, c2):
    n = rho.size
    for i in prange(n):
        if kind[i] == KIND_FLUID:
            rho[i] += dt * drho[i]
            P[i] = c2 * (rho[i] - rho0)


@njit(cache=True, parallel=True)
def _kick(vx, vy, C, rho, P, kind, ax, ay, dC, hdt, dt, rho0, c2):
    """Velocity Verlet: second half kick; ``C`` by one explicit step; solids' rho from P."""
    n = vx.size
    inv_c2 = 1.0 / c2
    for i in prange(n):
        if kind[i] != KIND_FLUID:
            rho[i] = rho0 + P[i] * inv_c2
            continue
        vx[i] += hdt * ax[i]
        vy[i] += hdt * ay[i]
        C[i] += dt * dC[i]


@njit(cache=True, parallel=True)
def nearest_solid(x, y, kind, C, C_cr, ptr, idx, Lx, Ly, h, dmin):
    """Distance to the nearest wall/deposit within ``h`` for fluid particles with C > C_cr."""
    n = x.size
    for i in prange(n):
        d2 = np.inf
        if kind[i] == KIND_FLUID and C[i] > C_cr:
            for k in range(ptr[i], ptr[i + 1]):
                j = entry(idx, k)
                if kind[j] == KIND_FLUID:
                    continue
                rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
                d2 = min(d2, r2)
        dmin[i] = math.sqrt(d2)


@njit(cache=True, parallel=True)
def _shift(x, y, vx, vy, rho, P, kind, grads, A, h, dt, umax, Lx, Ly, c2, rho0, cap):
    """Particle shifting (Skillen et al. 2013): dr = -A h |u|max dt grad(sum w W), capped.

    Velocity and density are corrected to the new position to first order with the
    gradients of the last stage; C is a Lagrangian label and is left as it is.
    """
    n = x.size
    D = A * h * umax * dt
    for i in prange(n):
        if kind[i] != KIND_FLUID:
            continue
        sx = -D * grads[i, 6]
        sy = -D * grads[i, 7]
        m = math.sqrt(sx * sx + sy * sy)
        if m > cap:
            sx *= cap / m
            sy *= cap / m
        x[i] = wrap(x[i] + sx, Lx)
        y[i] = wrap(y[i] + sy, Ly)
        vx[i] += sx * grads[i, 0] + sy * grads[i, 1]
        vy[i] += sx * grads[i, 2] + sy * grads[i, 3]
        rho[i] += (sx * grads[i, 4] + sy * grads[i, 5]) / c2
        P[i] = c2 * (rho[i] - rho0)


@njit(cache=True)
def _max_fluid_speed(vx, vy, kind):
    m = 0.0
    for i in range(vx.size):
        if kind[i] == KIND_FLUID:
            s = vx[i] * vx[i] + vy[i] * vy[i]
            m = max(m, s)
    return math.sqrt(m)


def make_drive(cfg: SPHConfig, geom: Geometry, dt: float) -> ConstantForce | ConstantRate:
    """The drive of :mod:`drive` for this configuration and time step."""
    K_est = estimated_permeability(cfg)
    t_relax = K_est / (cfg.nu * geom.porosity_discrete)
    if cfg.drive == "force":
        return ConstantForce(cfg.g, relaxation_time=t_relax)
    U = cfg.target_velocity
    assert U is not None  # drive "rate" (validate() admits only "force" and "rate")
    t_c = cfg.drive_response_time
    if t_c is None:
        t_c = max(2.0 * t_relax, 2.0 * max(geom.Lx, geom.Ly) / cfg.c, 50.0 * dt)
    g_max = geom.h * (0.25 / dt) ** 2
    if cfg.g_max is not None:
        g_max = min(g_max, cfg.g_max)
    return ConstantRate(U, cfg.nu * U / K_est, t_c, g_max, plant_time=t_relax)


class Solver:
    """Holds the state, scratch arrays and neighbour list; :meth:`step` advances by ``dt``."""

    def __init__(self, cfg: SPHConfig, geom: Geometry, state: State) -> None:
        self.cfg, self.geom, self.state = cfg, geom, state
        self.dt = cfg.time_step()
        self.drive = make_drive(cfg, geom, self.dt)
        self.h = geom.h
        self.Lx, self.Ly = geom.Lx, geom.Ly
        self.c2 = cfg.c * cfg.c
        n = geom.n_total

        def z() -> np.ndarray:
            return np.zeros(n)

        self.vol, self.sd = z(), z()
        self.ax, self.ay, self.drho, self.dC, self.dmin = z(), z(), z(), z(), z()
        self.verlet = cfg.integrator == "verlet"
        if not self.verlet:   # midpoint stage arrays
            self.xh, self.yh, self.vxh, self.vyh, self.rhoh, self.Ch = z(), z(), z(), z(), z(), z()
        self.vwx, self.vwy, self.base, self.den = z(), z(), z(), z()
        self.fluid_share, self.vbx, self.vby, self.Ptmp = z(), z(), z(), z()
        self.pair_w = np.zeros(0)             # wall_prepare's Neumann weights, per list entry
        self.flag = np.zeros(n, np.bool_)
        self.pocket = np.zeros(n, np.bool_)
        self.grads = np.zeros((n, 8))
        self.fit_coef = np.zeros((n, FIT_COLUMNS))   # wall_condition "surface": the local fits
        self.fit_n = np.zeros(n, np.int64)
        self.dsurf = np.zeros(n)              # each deposit's depth below its fitted surface
        self.fit_pcoef = np.zeros((n, PFIT_COLUMNS))
        self.gradrho = np.zeros((n, 2))       # delta-SPH correction (zeros: Molteni's term)
        self.lren = np.zeros((n, 3))          # the fluid pass's renormalisation, per particle
        self.antuono = cfg.density_diffusion == "antuono" and cfg.delta > 0.0
        self.nlist = NeighbourList(self.Lx, self.Ly, self.h, cfg.skin_factor * self.h)
        self.nlist.build(state.x, state.y)
        unset = (state.kind == KIND_DEPOSIT) & (state.nsx == 0.0) & (state.nsy == 0.0)
        if unset.any():   # deposits laid by hand (tests, imported states): their normals (10)
            fluid_normals(x=state.x, y=state.y, vol=state.mass / state.rho, kind=state.kind,
                          ptr=self.nlist.ptr, idx=self.nlist.idx, Lx=self.Lx, Ly=self.Ly,
                          h=self.h, nx_out=state.nsx, ny_out=state.nsy, mask=unset)
        if self.verlet:
            if state.ax is None or state.ay is None:
                # a fresh run (or a checkpoint without them): accelerations of the initial state
                self.rates(state.x, state.y, state.vx, state.vy, state.rho, state.C)
                state.ax, state.ay = self.ax.copy(), self.ay.copy()
            self.ax, self.ay = state.ax, state.ay     # the fluid pass writes into the state
        else:
            state.ax = state.ay = None
        self.relax_steps = cfg.capture_relax_steps(self.dt)
        self.p_capture = (min(1.0, cfg.deposition_every * self.dt / cfg.capture_time)
                          if cfg.capture_time else 1.0)
        self.n_spinup_steps, self.n_steps = cfg.step_counts(self.dt)
        self.deposits_made = 0
        self.deposits_released = 0
        self.deposits_enclosed = 0
        self.deposits_sealed = 0
        if state.changed_at is None:
            state.changed_at = np.full(n, -1, np.int64)
        self.min_age_steps, self.recapture_steps = cfg.hysteresis_steps(self.dt)

    # ------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.state.step * self.dt

    @property
    def injection_time(self) -> float:
        """Time since injection started (negative during the spin-up)."""
        return (self.state.step - self.n_spinup_steps) * self.dt

    def superficial_velocity(self) -> float:
        s = self.state
        return superficial_velocity(s.vx, s.rho, s.mass, s.kind, self.Lx * self.Ly)

    @property
    def injecting(self) -> bool:
        return self.cfg.inject and self.state.step >= self.n_spinup_steps

    def _pair_weights(self, nnz: int) -> np.ndarray:
        """The Neumann sums' pair weights, one per neighbour-list entry (resized with the list)."""
        if self.pair_w.size != nnz:
            self.pair_w = np.zeros(nnz)
        return self.pair_w

    def _wall_pass(self, x, y, vx, vy, rho) -> None:
        """Volumes, signed distances, wall velocities and the Neumann sums' constant parts."""
        cfg, s = self.cfg, self.state
        g = self.geom
        ptr, idx = self.nlist.ptr, self.nlist.idx
        _prepare(x=x, y=y, rho=rho, kind=s.kind, mass=s.mass, P=s.P, rho0=cfg.rho0, c2=self.c2,
                 gtype=g.gtype, gp=g.gparams, vol=self.vol, sd=self.sd)
        wall_prepare(x=x, y=y, vx=vx, vy=vy, vol=self.vol, kind=s.kind, sd=self.sd, ptr=ptr,
                     idx=idx, Lx=self.Lx, Ly=self.Ly, h=self.h, dx=g.dx,
                     cap=cfg.wall_extrapolation_cap, rho0=cfg.rho0, gx=self.drive.g, gy=0.0,
                     nstore_x=s.nsx, nstore_y=s.nsy, vwx=self.vwx, vwy=self.vwy, base=self.base,
                     den=self.den, fluid_share=self.fluid_share, vbx=self.vbx, vby=self.vby,
                     pair_w=self._pair_weights(idx.size))
        if cfg.wall_condition == "surface":
            # velocity fit, the pressure fit it makes consistent, the velocity fit again with
            # that pressure's gradient along the wall (wall_fit.py; a lagged or iterated
            # coupling of the two fits diverged in trials)
            self._fit_velocity(x, y, vx, vy, with_pfit=False)
            self._fit_pressure(x, y)
            self._fit_velocity(x, y, vx, vy, with_pfit=True)
            wall_fit_apply(x=x, y=y, vx=vx, vy=vy, kind=s.kind, sd=self.sd, nsx=s.nsx,
                           nsy=s.nsy, ptr=ptr, idx=idx, Lx=self.Lx, Ly=self.Ly, h=self.h,
                           kappa=self._kappa(), coef=self.fit_coef, nfit=self.fit_n,
                           d_own=FIT_OWN_DEPTH * g.dx, fit_deposits=cfg.fit_deposit_surfaces,
                           dsurf=self.dsurf, vwx=self.vwx, vwy=self.vwy)

    def _fit_velocity(self, x, y, vx, vy, with_pfit: bool) -> None:
        """Each grain wall's (and deposit's) velocity fit (wall_fit.py); ``with_pfit``: take
        the wall's pressure gradient from the pressure fits in ``fit_pcoef``."""
        cfg, s = self.cfg, self.state
        wall_fit_velocity(x=x, y=y, vx=vx, vy=vy, P=s.P, vol=self.vol, kind=s.kind, sd=self.sd,
                          nsx=s.nsx, nsy=s.nsy, ptr=self.nlist.ptr, idx=self.nlist.idx,
                          Lx=self.Lx, Ly=self.Ly, h=self.h, dx=self.geom.dx,
                          kappa=self._kappa(), mu=cfg.mu, rho0=cfg.rho0, gx=self.drive.g,
                          gy=0.0, cond_min=FIT_COND_MIN, fit_deposits=cfg.fit_deposit_surfaces,
                          coef=self.fit_coef, nfit_out=self.fit_n, dsurf=self.dsurf,
                          pcoef=self.fit_pcoef, with_pfit=with_pfit)

    def _kappa(self) -> float:
        """The grains' surface curvature (0 for the channel's plates)."""
        return 2.0 / self.cfg.D if self.cfg.geometry == "array" else 0.0

    def _fit_pressure(self, x, y) -> None:
        """Each grain wall's pressure fit (wall_fit.py) from the fluid's pressures now."""
        cfg, s = self.cfg, self.state
        wall_fit_pressure(x=x, y=y, P=s.P, vol=self.vol, kind=s.kind, sd=self.sd, nsx=s.nsx,
                          nsy=s.nsy, ptr=self.nlist.ptr, idx=self.nlist.idx, Lx=self.Lx,
                          Ly=self.Ly, h=self.h, mu=cfg.mu, rho0=cfg.rho0, gx=self.drive.g,
                          gy=0.0, kappa=self._kappa(), coef=self.fit_coef, nfit=self.fit_n,
                          cond_min=FIT_COND_MIN, pcoef=self.fit_pcoef)

    def _wall_pressure(self, x, y) -> None:
        cfg, s = self.cfg, self.state
        ptr, idx = self.nlist.ptr, self.nlist.idx
        P, Pt = s.P, self.Ptmp
        for _ in range(cfg.wall_iterations):
            wall_pressure_sweep(P=P, Pout=Pt, kind=s.kind, ptr=ptr, idx=idx, base=self.base,
                                den=self.den, pair_w=self.pair_w)
            P, Pt = Pt, P
        if P is not s.P:
            s.P[:] = P
        if cfg.wall_condition == "surface" and WALL_FIT_PRESSURE:
            self._fit_pressure(x, y)
            wall_fit_pressure_apply(x=x, y=y, P=s.P, kind=s.kind, sd=self.sd, nsx=s.nsx,
                                    nsy=s.nsy, ptr=ptr, idx=idx, Lx=self.Lx, Ly=self.Ly,
                                    h=self.h, mu=cfg.mu, rho0=cfg.rho0, gx=self.drive.g, gy=0.0,
                                    kappa=self._kappa(), coef=self.fit_coef, nfit=self.fit_n,
                                    d_own=FIT_OWN_DEPTH * self.geom.dx, pcoef=self.fit_pcoef)

    def _fluid_pass(self, x, y, vx, vy, rho, C, drho, with_pressure: bool = True) -> None:
        cfg, s = self.cfg, self.state
        if self.antuono:
            density_gradient(x=x, y=y, rho=rho, vol=self.vol, kind=s.kind, ptr=self.nlist.ptr,
                             idx=self.nlist.idx, Lx=self.Lx, Ly=self.Ly, h=self.h,
                             out=self.gradrho)
        fluid_rates(x=x, y=y, vx=vx, vy=vy, rho=rho, C=C, P=s.P, vol=self.vol, kind=s.kind,
                    vwx=self.vwx, vwy=self.vwy, ptr=self.nlist.ptr, idx=self.nlist.idx,
                    Lx=self.Lx, Ly=self.Ly, h=self.h, c=cfg.c, mu=cfg.mu,
                    mu_pair=cfg.deposit_pair_viscosity_ratio, Dc=cfg.Dc, gx=self.drive.g, gy=0.0,
                    delta=cfg.delta, ax=self.ax, ay=self.ay, drho=drho, dC=self.dC,
                    dmin=self.dmin, grads=self.grads, gradrho=self.gradrho, lren=self.lren,
                    with_density=True, with_pressure=with_pressure)

    def rates(self, x, y, vx, vy, rho, C) -> None:
        """Wall pass (extrapolation, Neumann sweeps) then the fluid pass, into self.ax..dC."""
        self._wall_pass(x, y, vx, vy, rho)
        self._wall_pressure(x, y)
        self._fluid_pass(x, y, vx, vy, rho, C, self.drho)

    def step(self) -> None:
        if self.verlet:
            self._step_verlet()
        else:
            self._step_midpoint()
        self._finish_step()

    def _step_verlet(self) -> None:
        cfg, s = self.cfg, self.state
        dt = self.dt
        _kick_drift(x=s.x, y=s.y, vx=s.vx, vy=s.vy, C=s.C, kind=s.kind, ax=s.ax, ay=s.ay,
                    hdt=0.5 * dt, dt=dt, Lx=self.Lx, Ly=self.Ly, gx=self.drive.g,
                    inject=self.injecting, C_in=cfg.C_in)
        self.nlist.update(s.x, s.y)
        self._wall_pass(s.x, s.y, s.vx, s.vy, s.rho)
        # drho/dt and the viscous terms at the new positions, then the pressures they give,
        # then the pressure gradient (same positions: the pass's renormalisation is reused)
        self._fluid_pass(s.x, s.y, s.vx, s.vy, s.rho, s.C, self.drho, with_pressure=False)
        _drift_density(rho=s.rho, P=s.P, kind=s.kind, drho=self.drho, dt=dt, rho0=cfg.rho0,
                       c2=self.c2)
        self._wall_pressure(s.x, s.y)
        add_pressure_gradient(x=s.x, y=s.y, rho=s.rho, P=s.P, vol=self.vol, kind=s.kind,
                              ptr=self.nlist.ptr, idx=self.nlist.idx, Lx=self.Lx, Ly=self.Ly,
                              h=self.h, gx=self.drive.g, gy=0.0, lren=self.lren, ax=s.ax,
                              ay=s.ay, grads=self.grads)
        _kick(vx=s.vx, vy=s.vy, C=s.C, rho=s.rho, P=s.P, kind=s.kind, ax=s.ax, ay=s.ay,
              dC=self.dC, hdt=0.5 * dt, dt=dt, rho0=cfg.rho0, c2=self.c2)

    def _step_midpoint(self) -> None:
        cfg, s = self.cfg, self.state
        dt = self.dt
        inject = self.injecting
        self.rates(s.x, s.y, s.vx, s.vy, s.rho, s.C)
        _predict(x=s.x, y=s.y, vx=s.vx, vy=s.vy, rho=s.rho, C=s.C, kind=s.kind, ax=self.ax,
                 ay=self.ay, drho=self.drho, dC=self.dC, hdt=0.5 * dt, Lx=self.Lx, Ly=self.Ly,
                 xh=self.xh, yh=self.yh, vxh=self.vxh, vyh=self.vyh, rhoh=self.rhoh, Ch=self.Ch)
        self.nlist.update(self.xh, self.yh)
        self.rates(self.xh, self.yh, self.vxh, self.vyh, self.rhoh, self.Ch)
        _correct(x=s.x, y=s.y, vx=s.vx, vy=s.vy, rho=s.rho, C=s.C, P=s.P, kind=s.kind,
                 vxh=self.vxh, vyh=self.vyh, ax=self.ax, ay=self.ay, drho=self.drho, dC=self.dC,
                 dt=dt, Lx=self.Lx, Ly=self.Ly, gx=self.drive.g, inject=inject, C_in=cfg.C_in,
                 rho0=cfg.rho0, c2=self.c2)

    def _finish_step(self) -> None:
        """Shifting, the volume constraint, the neighbour check and the deposition rules."""
        cfg, s = self.cfg, self.state
        dt = self.dt
        inject = self.injecting
        if cfg.shift_A > 0.0:
            umax = _max_fluid_speed(s.vx, s.vy, s.kind)
            _shift(x=s.x, y=s.y, vx=s.vx, vy=s.vy, rho=s.rho, P=s.P, kind=s.kind,
                   grads=self.grads, A=cfg.shift_A, h=self.h, dt=dt, umax=umax, Lx=self.Lx,
                   Ly=self.Ly, c2=self.c2, rho0=cfg.rho0, cap=0.05 * self.h)
        if cfg.volume_correction:
            volume_correction(rho=s.rho, P=s.P, kind=s.kind, mass=s.mass, rho0=cfg.rho0,
                               c2=self.c2)
        self.nlist.update(s.x, s.y)
        s.step += 1
        self.drive.update(self.superficial_velocity(), dt)
        if self.relax_steps and self.deposits_made:
            relax_new_deposits(kind=s.kind, vx=s.vx, vy=s.vy, changed_at=s.changed_at,
                               step=s.step, relax_steps=self.relax_steps)
        if cfg.deposition and inject and s.step % cfg.deposition_every == 0:
            self._deposit()
        if cfg.sort_every and s.step % cfg.sort_every == 0:
            self._sort_by_position()

    def _sort_by_position(self) -> None:
        """Re-order all particle arrays row-major by position (as the initial lattice), so that
        neighbours stay close in memory as the flow mixes the particles (a scrambled order at
        138k particles runs 2.2-3x slower). At fixed steps: runs and restarts stay
        deterministic."""
        s = self.state
        p = self.nlist.sort_order(s.x, s.y, self.geom.dx)
        if np.array_equal(p, np.arange(p.size)):
            return
        for name, arr in s.arrays().items():
            arr[:] = arr[p]
        self.nlist.build(s.x, s.y)

    def _deposit(self) -> None:
        cfg, s = self.cfg, self.state
        assert s.changed_at is not None  # __init__ fills it when the state lacks it
        ptr, idx = self.nlist.ptr, self.nlist.idx
        if cfg.reentrainment:
            # from the last wall pass (corrector stage), before this step's new deposits
            release_candidates(kind=s.kind, fluid_share=self.fluid_share, vbx=self.vbx,
                               vby=self.vby, exposure=cfg.release_exposure,
                               V_release=cfg.v_release, changed_at=s.changed_at, step=s.step,
                               min_age_steps=self.min_age_steps, flag=self.flag)
            rel = np.flatnonzero(self.flag)
            if rel.size:
                s.kind[rel] = KIND_FLUID
                s.changed_at[rel] = s.step
                s.vx[rel] = self.vbx[rel]
                s.vy[rel] = self.vby[rel]
                self.deposits_released += int(rel.size)
        nearest_solid(x=s.x, y=s.y, kind=s.kind, C=s.C, C_cr=cfg.C_cr, ptr=ptr, idx=idx,
                      Lx=self.Lx, Ly=self.Ly, h=cfg.capture_factor * self.h, dmin=self.dmin)
        deposition_candidates(kind=s.kind, vx=s.vx, vy=s.vy, C=s.C, dmin=self.dmin, C_cr=cfg.C_cr,
                              V_cr=cfg.V_cr, capture=cfg.capture_factor * self.h,
                              changed_at=s.changed_at, step=s.step,
                              recapture_steps=self.recapture_steps, flag=self.flag,
                              p_capture=self.p_capture)
        if self.deposits_made and cfg.enclosed_share > 0.0:
            enclosed_fluid(x=s.x, y=s.y, vol=self.vol, kind=s.kind, ptr=ptr, idx=idx, Lx=self.Lx,
                           Ly=self.Ly, h=self.h, share_min=cfg.enclosed_share, flag=self.pocket)
            self.pocket &= ~self.flag
            self.deposits_enclosed += int(self.pocket.sum())
            self.flag |= self.pocket          # the mask of new deposits, for their normals
        if (cfg.seal_pockets and s.step % (SEAL_CHECK_EVERY * cfg.deposition_every) == 0
                and (self.deposits_made or self.flag.any())):
            # the deposits may have closed a pore: its fluid joins the deposit
            if sealed_pockets(x=s.x, y=s.y, kind=s.kind, ptr=ptr, idx=idx, Lx=self.Lx, Ly=self.Ly,
                              reach=1.5 * self.geom.dx, flag=self.pocket):
                self.pocket &= ~self.flag
                self.deposits_sealed += int(self.pocket.sum())
                self.flag |= self.pocket
        new = np.flatnonzero(self.flag)
        if new.size:
            s.kind[new] = KIND_DEPOSIT
            s.changed_at[new] = s.step
            if not self.relax_steps:   # else the velocity ramps to zero (relax_new_deposits)
                s.vx[new] = 0.0
                s.vy[new] = 0.0
            fluid_normals(x=s.x, y=s.y, vol=self.vol, kind=s.kind, ptr=ptr, idx=idx, Lx=self.Lx,
                          Ly=self.Ly, h=self.h, nx_out=s.nsx, ny_out=s.nsy, mask=self.flag)
            self.deposits_made += int(new.size)
