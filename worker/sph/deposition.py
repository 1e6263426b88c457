"""The deposition rule (spec section 2, "Deposition") and the optional re-entrainment rule.

A fluid particle becomes a deposit when all three hold (thresholds are parameters):

1. ``C > C_cr``;
2. its nearest wall or deposit particle is closer than the capture distance (default ``h``);
3. ``|v| < V_cr``.

Deposits are immobile (velocity zero), solids for the pressure condition, and interact with
the fluid through the pair viscosity ``(1 + k) mu / 2`` (``k = 10``), see :mod:`operators`.

Re-entrainment (switchable): a deposit whose kernel sum is at least ``release_exposure``
fluid (it sits on the deposit's surface) and whose surrounding fluid moves faster than
``V_release`` (default ``2 V_cr``) is released back into the flow with that fluid's mean
velocity (so it does not satisfy condition 3 again at once).

Hysteresis (against deposit/fluid flicker at the release threshold): besides the release
speed above the capture speed, a deposit must have existed for ``deposit_min_age`` before
it can be released, and a released particle cannot be captured again for
``recapture_delay`` (both default to ``h / V_release``, the time the released floc needs to
be carried one kernel radius at the release speed, i.e. off the deposit it left). Both are
counted in steps from ``changed_at``, the step of each particle's last change of kind
(``-1``: never), which is part of the state (and of the checkpoint).

Attachment kinetics (``capture_time``, off by default): a particle that meets the three
conditions is captured with probability ``deposition_every dt / capture_time`` per rule
application, i.e. at the first-order rate ``1 / capture_time``, instead of at once. Without
it the whole near-wall layer that the injected front reaches is captured in the same step,
and the layer beside it a step later: the throats close within a few acoustic times and
each burst launches a pressure wave. The draw is a hash of (particle, step), so it is the
same for any thread count and across restarts.

Enclosed pockets: a fluid particle next to a deposit whose kernel sum is less than
``enclosed_share`` fluid (default 0.3; at a plane wall the share is above 0.5) has been
closed in by the deposit and joins it (:func:`enclosed_fluid`, counted as
``deposits_enclosed``); left as fluid it goes numerically unstable.

Every candidate is decided from the state before any conversion in the same call (a Jacobi
update), so the outcome does not depend on particle order or thread count.

3-D (:class:`worker.sph.solver3d.Solver3D`): the ``*_3d`` kernels below are the same rules
with the third coordinate and velocity component (the speed of conditions 3 and of the
release rule is ``|v|`` of all three); the 2-D kernels are left as they were.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from worker.sph.kernel import KIND_DEPOSIT, KIND_FLUID, wendland_w, wendland_w3
from worker.sph.neighbours import separation, separation3


@njit(cache=True, inline="always")
def uniform_hash(i, step):
    """A uniform number in [0, 1) from (particle index, step): splitmix64 of the pair.

    Deterministic and independent of the thread count, so runs and restarts stay bit for bit.
    """
    z = np.uint64(i) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(step) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, parallel=True)
def deposition_candidates(kind, vx, vy, C, dmin, C_cr, V_cr, capture, changed_at, step,
                          recapture_steps, flag, p_capture=1.0):
    """Flag fluid particles that satisfy the three conditions and are not within
    ``recapture_steps`` of their release; fills ``flag``.

    With ``p_capture < 1`` a qualifying particle is captured with that probability per call
    (first-order attachment kinetics, rate ``1 / capture_time``), drawn from
    :func:`uniform_hash`."""
    n = kind.size
    v2 = V_cr * V_cr
    for i in prange(n):
        ok = (kind[i] == KIND_FLUID and C[i] > C_cr and dmin[i] < capture
              and vx[i] * vx[i] + vy[i] * vy[i] < v2
              and (changed_at[i] < 0 or step - changed_at[i] >= recapture_steps))
        if ok and p_capture < 1.0:
            ok = uniform_hash(i, step) < p_capture
        flag[i] = ok


@njit(cache=True)
def release_candidates(kind, fluid_share, vbx, vby, exposure, V_release, changed_at, step,
                       min_age_steps, flag):
    n = kind.size
    v2 = V_release * V_release
    for i in range(n):
        flag[i] = (kind[i] == KIND_DEPOSIT and fluid_share[i] >= exposure
                   and vbx[i] * vbx[i] + vby[i] * vby[i] > v2
                   and step - changed_at[i] >= min_age_steps)


@njit(cache=True, parallel=True)
def relax_new_deposits(kind, vx, vy, changed_at, step, relax_steps):
    """Ramp each new deposit's velocity linearly to zero over ``relax_steps`` after capture.

    ``v(age) = v_capture (1 - age / N)``: one step scales by ``(N - age) / (N - age + 1)``.
    The deposit's position is fixed from capture; only the velocity the fluid sees (its
    no-slip value) goes to rest gradually, so a capture does not launch a pressure wave.
    """
    n = kind.size
    for i in prange(n):
        if kind[i] != KIND_DEPOSIT:
            continue
        age = step - changed_at[i]
        if age >= relax_steps:
            vx[i] = 0.0
            vy[i] = 0.0
        elif age > 0:
            f = (relax_steps - age) / (relax_steps - age + 1.0)
            vx[i] *= f
            vy[i] *= f


@njit(cache=True, parallel=True)
def enclosed_fluid(x, y, vol, kind, ptr, idx, Lx, Ly, h, share_min, flag):
    """Flag fluid particles next to a deposit whose kernel sum is less than ``share_min``
    fluid: pockets the deposit has closed around (they no longer take part in the flow).

    Such a particle sees few fluid neighbours and many solids whose extrapolated no-slip
    velocities oppose its own (up to ``wall_extrapolation_cap`` times), which makes its
    viscous term several times stiffer than the step allows: left as fluid, its velocity
    grows exponentially within a few dozen steps. It joins the deposit instead.
    """
    n = x.size
    h2 = h * h
    for i in prange(n):
        flag[i] = False
        if kind[i] != KIND_FLUID:
            continue
        near_deposit = False    # first the cheap test: most fluid has no deposit in reach
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if kind[j] == KIND_DEPOSIT:
                _rx, _ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
                if r2 < h2:
                    near_deposit = True
                    break
        if not near_deposit:
            continue
        s_fluid = 0.0
        s_all = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
            if r2 >= h2:
                continue
            w = wendland_w(math.sqrt(r2), h) * vol[j]
            s_all += w
            if kind[j] == KIND_FLUID:
                s_fluid += w
        flag[i] = s_all > 0.0 and s_fluid < share_min * s_all


@njit(cache=True)
def sealed_pockets(x, y, kind, ptr, idx, Lx, Ly, reach, flag):
    """Flag the fluid cut off from every flow path; returns how many particles.

    Fluid particles closer than ``reach`` are connected; a connected set carries flow along
    x only if it closes on itself across the periodic x boundary (a walk through it comes
    back shifted by ``Lx``). A set that does not is a pore the deposits have sealed: its
    fluid takes no part in the Darcy flow, and, cut off from the rest, its density drifts
    (a dead-zone column between two grains sealed at both ends reached -18 % of rho0 while
    the connected fluid stayed within 3.5 %, until the run blew up). Nothing is flagged when
    no set carries flow (the drive reports a blocked cell; the fluid is left as it is).
    """
    n = x.size
    comp = np.full(n, -1, np.int64)
    ux = np.zeros(n)
    order = np.empty(n, np.int64)
    wraps = np.zeros(n, np.bool_)
    r2max = reach * reach
    w = 0
    any_wraps = False
    for s in range(n):
        flag[s] = False
    for s in range(n):
        if kind[s] != KIND_FLUID or comp[s] >= 0:
            continue
        start = w
        comp[s] = s
        ux[s] = x[s]
        order[w] = s
        w += 1
        head = start
        closes = False
        while head < w:
            i = order[head]
            head += 1
            for k in range(ptr[i], ptr[i + 1]):
                j = idx[k]
                if kind[j] != KIND_FLUID:
                    continue
                rx, _ry, r2 = separation(x[j], y[j], x[i], y[i], Lx, Ly)
                if r2 >= r2max:
                    continue
                X = ux[i] + rx
                if comp[j] < 0:
                    comp[j] = s
                    ux[j] = X
                    order[w] = j
                    w += 1
                elif abs(ux[j] - X) > 0.5 * Lx:
                    closes = True
        wraps[s] = closes
        any_wraps = any_wraps or closes
    if not any_wraps:
        return 0
    count = 0
    for i in range(n):
        if kind[i] == KIND_FLUID and not wraps[comp[i]]:
            flag[i] = True
            count += 1
    return count


def deposition_rule_mask(kind: np.ndarray, vx: np.ndarray, vy: np.ndarray, C: np.ndarray,
                         dmin: np.ndarray, C_cr: float, V_cr: float, capture: float,
                         changed_at: np.ndarray | None = None, step: int = 0,
                         recapture_steps: int = 0) -> np.ndarray:
    """Boolean mask of the particles that deposit now (the three-condition rule)."""
    flag = np.zeros(kind.size, np.bool_)
    if changed_at is None:
        changed_at = np.full(kind.size, -1, np.int64)
    deposition_candidates(kind, vx, vy, C, dmin, C_cr, V_cr, capture, changed_at, step,
                          recapture_steps, flag)
    return flag


def release_rule_mask(kind: np.ndarray, fluid_share: np.ndarray, vbx: np.ndarray,
                      vby: np.ndarray, exposure: float, V_release: float,
                      changed_at: np.ndarray | None = None, step: int = 0,
                      min_age_steps: int = 0) -> np.ndarray:
    """Boolean mask of the deposits released now (the re-entrainment rule)."""
    flag = np.zeros(kind.size, np.bool_)
    if changed_at is None:
        changed_at = np.full(kind.size, -1, np.int64)
    release_candidates(kind, fluid_share, vbx, vby, exposure, V_release, changed_at, step,
                       min_age_steps, flag)
    return flag


# ---------------------------------------------------------------------------------- 3-D
@njit(cache=True, parallel=True)
def nearest_solid_3d(x, y, z, kind, C, C_cr, ptr, idx, Lx, Ly, Lz, h, dmin):
    """Distance to the nearest wall/deposit within ``h`` for fluid particles with C > C_cr
    (``inf`` otherwise), as 2-D ``integrator.nearest_solid``."""
    n = x.size
    h2 = h * h
    for i in prange(n):
        d2 = np.inf
        if kind[i] == KIND_FLUID and C[i] > C_cr:
            for k in range(ptr[i], ptr[i + 1]):
                j = idx[k]
                if kind[j] == KIND_FLUID:
                    continue
                _rx, _ry, _rz, r2 = separation3(x[i], y[i], z[i], x[j], y[j], z[j], Lx, Ly, Lz)
                if r2 < h2:
                    d2 = min(d2, r2)
        dmin[i] = math.sqrt(d2)


@njit(cache=True, parallel=True)
def deposition_candidates_3d(kind, vx, vy, vz, C, dmin, C_cr, V_cr, capture, changed_at,
                             step, recapture_steps, flag, p_capture=1.0):
    """:func:`deposition_candidates` with ``|v|`` of the three components."""
    n = kind.size
    v2 = V_cr * V_cr
    for i in prange(n):
        ok = (kind[i] == KIND_FLUID and C[i] > C_cr and dmin[i] < capture
              and vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i] < v2
              and (changed_at[i] < 0 or step - changed_at[i] >= recapture_steps))
        if ok and p_capture < 1.0:
            ok = uniform_hash(i, step) < p_capture
        flag[i] = ok


@njit(cache=True)
def release_candidates_3d(kind, fluid_share, vbx, vby, vbz, exposure, V_release, changed_at,
                          step, min_age_steps, flag):
    """:func:`release_candidates` with the three components of the surrounding fluid's
    mean velocity."""
    n = kind.size
    v2 = V_release * V_release
    for i in range(n):
        flag[i] = (kind[i] == KIND_DEPOSIT and fluid_share[i] >= exposure
                   and vbx[i] * vbx[i] + vby[i] * vby[i] + vbz[i] * vbz[i] > v2
                   and step - changed_at[i] >= min_age_steps)


@njit(cache=True, parallel=True)
def relax_new_deposits_3d(kind, vx, vy, vz, changed_at, step, relax_steps):
    """:func:`relax_new_deposits` for three components."""
    n = kind.size
    for i in prange(n):
        if kind[i] != KIND_DEPOSIT:
            continue
        age = step - changed_at[i]
        if age >= relax_steps:
            vx[i] = 0.0
            vy[i] = 0.0
            vz[i] = 0.0
        elif age > 0:
            f = (relax_steps - age) / (relax_steps - age + 1.0)
            vx[i] *= f
            vy[i] *= f
            vz[i] *= f


@njit(cache=True, parallel=True)
def enclosed_fluid_3d(x, y, z, vol, kind, ptr, idx, Lx, Ly, Lz, h, share_min, flag):
    """:func:`enclosed_fluid` in 3-D (the 3-D kernel's sums)."""
    n = x.size
    h2 = h * h
    for i in prange(n):
        flag[i] = False
        if kind[i] != KIND_FLUID:
            continue
        near_deposit = False
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            if kind[j] == KIND_DEPOSIT:
                _rx, _ry, _rz, r2 = separation3(x[i], y[i], z[i], x[j], y[j], z[j], Lx, Ly, Lz)
                if r2 < h2:
                    near_deposit = True
                    break
        if not near_deposit:
            continue
        s_fluid = 0.0
        s_all = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            _rx, _ry, _rz, r2 = separation3(x[i], y[i], z[i], x[j], y[j], z[j], Lx, Ly, Lz)
            if r2 >= h2:
                continue
            w = wendland_w3(math.sqrt(r2), h) * vol[j]
            s_all += w
            if kind[j] == KIND_FLUID:
                s_fluid += w
        flag[i] = s_all > 0.0 and s_fluid < share_min * s_all


@njit(cache=True)
def sealed_pockets_3d(x, y, z, kind, ptr, idx, Lx, Ly, Lz, reach, flag):
    """:func:`sealed_pockets` in 3-D: fluid connected (closer than ``reach``) into sets; a
    set that does not close on itself across the periodic x boundary carries no flow along
    x and is flagged (nothing is flagged when no set does). Returns the count."""
    n = x.size
    comp = np.full(n, -1, np.int64)
    ux = np.zeros(n)
    order = np.empty(n, np.int64)
    wraps = np.zeros(n, np.bool_)
    r2max = reach * reach
    w = 0
    any_wraps = False
    for s in range(n):
        flag[s] = False
    for s in range(n):
        if kind[s] != KIND_FLUID or comp[s] >= 0:
            continue
        start = w
        comp[s] = s
        ux[s] = x[s]
        order[w] = s
        w += 1
        head = start
        closes = False
        while head < w:
            i = order[head]
            head += 1
            for k in range(ptr[i], ptr[i + 1]):
                j = idx[k]
                if kind[j] != KIND_FLUID:
                    continue
                rx, _ry, _rz, r2 = separation3(x[j], y[j], z[j], x[i], y[i], z[i], Lx, Ly, Lz)
                if r2 >= r2max:
                    continue
                X = ux[i] + rx
                if comp[j] < 0:
                    comp[j] = s
                    ux[j] = X
                    order[w] = j
                    w += 1
                elif abs(ux[j] - X) > 0.5 * Lx:
                    closes = True
        wraps[s] = closes
        any_wraps = any_wraps or closes
    if not any_wraps:
        return 0
    count = 0
    for i in range(n):
        if kind[i] == KIND_FLUID and not wraps[comp[i]]:
            flag[i] = True
            count += 1
    return count


def deposition_rule_mask_3d(kind: np.ndarray, vx: np.ndarray, vy: np.ndarray, vz: np.ndarray,
                            C: np.ndarray, dmin: np.ndarray, C_cr: float, V_cr: float,
                            capture: float, changed_at: np.ndarray | None = None,
                            step: int = 0, recapture_steps: int = 0) -> np.ndarray:
    """Boolean mask of the particles that deposit now (the three-condition rule, 3-D)."""
    flag = np.zeros(kind.size, np.bool_)
    if changed_at is None:
        changed_at = np.full(kind.size, -1, np.int64)
    deposition_candidates_3d(kind, vx, vy, vz, C, dmin, C_cr, V_cr, capture, changed_at, step,
                             recapture_steps, flag)
    return flag
