"""Wall and deposit particles: no-slip velocity extrapolation, normals (10), pressure from (9).

Velocity. Wall particles never move (velocity zero). For the fluid's viscous and divergence
operators a grain-wall particle at depth ``d_w`` below the surface carries the antisymmetric
extrapolation of the nearby fluid velocity,

    v_w = - min(d_w / dbar, cap) * vbar,    vbar = sum_f W w v_f / sum_f W w,
                                            dbar = sum_f W w sd_f / sum_f W w,

so that a velocity varying linearly with distance from the surface vanishes *on* the surface
(the Morris 1997 / Adami 2012 idea; with ``v_w = 0`` the no-slip condition would sit half a
spacing inside the grain and a 20-particle channel would run ~10 % fast). Deposit particles
have no analytic surface and, with this condition, carry their own velocity: zero, except
for a new deposit whose velocity is ramped to zero over ``capture_relax_time`` after capture
(see :func:`~worker.sph.deposition.relax_new_deposits`). The fitted condition
(``wall_condition = "surface"``, :mod:`worker.sph.wall_fit`) fits grain walls in the frame
of the exact surface and deposits in that of a local plane.

Normal. ``n_i = sum_f w_f grad W_if / |...|`` over fluid neighbours, as (10); where a solid
particle sees too little fluid for that sum to be meaningful (``|sum| h < 0.05``) the stored
normal is used (the exact geometric normal for grain walls, the (10) normal at deposition
time for deposits).

Pressure. The Neumann condition (9), ``grad P . n = rho g . n``, gives each solid particle the
kernel-weighted extrapolation of its neighbours' pressures

    P_i = sum_j W_ij w_j [P_j + rho0 (g . n_i)(n_i . r_ij)] / sum_j W_ij w_j,

``j`` over all neighbours, fluid and solid, so wall pressures depend on each other and the
condition is iterated (Jacobi, ``wall_iterations`` sweeps per stage, default 3, the paper's
count), starting from the previous values. This is the paper's (11) with the kernel-weighted
average in place of the renormalised-gradient division: with walls filled to the kernel
depth, a first-layer wall particle has a complete kernel support, ``sum_j w_j B grad W_ij``
vanishes and (11) divides by nearly zero; the weighted form has positive weights and
converges for any wall thickness.

Deposits that see fluid take the extrapolation over their fluid neighbours only (as the
solid particles of Adami et al. 2012 do). A deposit is made of captured fluid particles at
irregular positions, often one or two particles thick with gaps; averaged over its solid
neighbours too, its pressure barely responds to a fluid particle pressed against it, so
fluid squeezes into the deposit (densities 25 % above rho0 were seen) and the run goes
unstable. From the fluid alone, a compressed neighbour raises the deposit's pressure and is
pushed back.
"""

from __future__ import annotations

import math

from numba import njit, prange

from worker.sph.kernel import FAST, KIND_DEPOSIT, KIND_FLUID, KIND_WALL, wendland_f, wendland_w
from worker.sph.neighbours import entry, separation


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_prepare(x, y, vx, vy, vol, kind, sd, ptr, idx, Lx, Ly, h, dx, cap, rho0,
                 gx, gy, nstore_x, nstore_y, vwx, vwy, base, den, fluid_share, vbx, vby,
                 pair_w):
    """Extrapolated wall velocities and the constant parts of each solid particle's
    pressure extrapolation.

    Also returns, per solid particle, the fluid share of its kernel sum and the mean fluid
    velocity around it (used by the re-entrainment rule), and in ``pair_w`` (aligned with
    ``idx``) the weight ``W_ij w_j`` each neighbour has in the Neumann sum (zero beyond
    ``h``, and for the solid neighbours of a deposit that extrapolates from fluid alone):
    the Jacobi sweeps of :func:`wall_pressure_sweep` then need no distances or kernels.
    Rows of fluid particles are left as they are.
    """
    n = x.size
    h2 = h * h
    for i in prange(n):
        if kind[i] == KIND_FLUID:
            vwx[i] = vx[i]
            vwy[i] = vy[i]
            continue
        sw = 0.0
        sall = 0.0
        svx = 0.0
        svy = 0.0
        ssd = 0.0
        nx_ = 0.0
        ny_ = 0.0
        # first moments sum W w r over all neighbours and over fluid ones: the Neumann
        # sum's normal part is n . (that moment), so one pass serves both
        rax = 0.0
        ray = 0.0
        rfx = 0.0
        rfy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
            if r2 >= h2:
                pair_w[k] = 0.0
                continue
            r = math.sqrt(r2)
            ww = wendland_w(r, h) * vol[j]
            pair_w[k] = ww
            sall += ww
            rax += ww * rx
            ray += ww * ry
            if kind[j] != KIND_FLUID:
                continue
            rfx += ww * rx
            rfy += ww * ry
            sw += ww
            svx += ww * vx[j]
            svy += ww * vy[j]
            ssd += ww * sd[j]
            f = wendland_f(r, h) * vol[j]
            nx_ += f * rx
            ny_ += f * ry
        nn = math.sqrt(nx_ * nx_ + ny_ * ny_)
        if nn * h > 0.05:
            nx_ /= nn
            ny_ /= nn
        else:
            nx_ = nstore_x[i]
            ny_ = nstore_y[i]
        # a deposit that sees fluid extrapolates from the fluid alone (see the module notes)
        fluid_only = kind[i] == KIND_DEPOSIT and sw > 0.0
        den[i] = sw if fluid_only else sall
        if fluid_only:
            for k in range(ptr[i], ptr[i + 1]):
                if kind[idx[k]] != KIND_FLUID:
                    pair_w[k] = 0.0
        fluid_share[i] = sw / sall if sall > 0.0 else 0.0
        if sw > 0.0:
            vbx[i] = svx / sw
            vby[i] = svy / sw
        else:
            vbx[i] = 0.0
            vby[i] = 0.0
        if kind[i] == KIND_WALL and sw > 0.0:
            dbar = max(ssd / sw, 0.1 * dx)
            ratio = min(-sd[i] / dbar, cap)
            vwx[i] = -ratio * svx / sw
            vwy[i] = -ratio * svy / sw
        else:
            # deposits: their own velocity, zero once a new deposit has come to rest
            vwx[i] = vx[i]
            vwy[i] = vy[i]
        # constant part of the Neumann extrapolation: the normal (g . n) correction
        gn = gx * nx_ + gy * ny_
        if fluid_only:
            base[i] = rho0 * gn * (nx_ * rfx + ny_ * rfy)
        else:
            base[i] = rho0 * gn * (nx_ * rax + ny_ * ray)


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_pressure_sweep(P, Pout, kind, ptr, idx, base, den, pair_w):
    """One Jacobi sweep of the Neumann condition: ``Pout`` for solids, ``P`` copied for fluid.

    ``pair_w`` holds the weights :func:`wall_prepare` stored (deposits that see fluid have
    weights on their fluid neighbours only)."""
    n = P.size
    for i in prange(n):
        if kind[i] == KIND_FLUID:
            Pout[i] = P[i]
            continue
        if not den[i] > 0.0:
            Pout[i] = 0.0
            continue
        acc = base[i]
        for k in range(ptr[i], ptr[i + 1]):
            acc += pair_w[k] * P[entry(idx, k)]
        Pout[i] = acc / den[i]


@njit(cache=True, parallel=True)
def fluid_normals(x, y, vol, kind, ptr, idx, Lx, Ly, h, nx_out, ny_out, mask):
    """(10) over fluid neighbours for the particles flagged in ``mask`` (new deposits)."""
    n = x.size
    h2 = h * h
    for i in prange(n):
        if not mask[i]:
            continue
        sx = 0.0
        sy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            if kind[j] != KIND_FLUID:
                continue
            rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
            if r2 < h2:
                f = wendland_f(math.sqrt(r2), h) * vol[j]
                sx += f * rx
                sy += f * ry
        nn = math.sqrt(sx * sx + sy * sy)
        if nn > 0.0:
            nx_out[i] = sx / nn
            ny_out[i] = sy / nn
