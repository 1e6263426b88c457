"""Second-order no-slip on 3-D grain surfaces (``Config3D.wall_condition = "surface"``).

The paper's wall (``fluid3d.wall_prepare_3d``) gives a wall particle at depth ``d_w`` the
linear extrapolation ``-(d_w / dbar) vbar`` of its fluid neighbours' mean velocity, capped;
that is exact for a velocity linear in the distance ``d`` to the surface and misses the
``d^2`` term, so the no-slip surface sits off the true one by a fraction of a spacing that
does not shrink relative to the spacing: first order. Here each grain-wall particle fits
its fluid neighbours in the frame of the exact surface (normal ``n``, tangents ``t1``,
``t2``, ``d`` the neighbour's exact distance to this wall's own sphere, ``tau`` its
tangential offset), after 2-D's second-order fit (2-D's :mod:`wall_fit` has gone to third
order since, 2026-12-23):

    u_t = alpha_t (d - kappa d^2 / 2) + beta_1 tau_1 d + beta_2 tau_2 d + b d^2,
    u_n = alpha_n d + gamma_1 tau_1 d + gamma_2 tau_2 d,

with ``b = G_t / (2 mu)`` the curvature the momentum balance on the wall imposes
(``mu lap u = grad p - rho0 g`` where ``u = 0``; ``G_t`` the tangential part of
``grad p - rho0 g``, ``grad p`` from a weighted least-squares plane through the fluid
neighbours' pressures) and ``kappa = 2 / R`` the sphere's mean curvature (the ``2/r d/dr``
of the spherical Laplacian; 0 for plates). ``alpha``, ``beta``, ``gamma`` are fitted
(weights ``W_if V_f``); where the fluid seen does not span the tangential directions
(relative determinant below :data:`FIT_COND_MIN`) only ``alpha`` is.

A wall within :data:`FIT_OWN_DEPTH` spacings of the surface takes its own fit at its own
position (``tau = 0``, ``d = sd_i < 0``); a deeper one, whose fluid is a thin sliver at the
edge of its kernel, takes its shallow neighbours' fits evaluated at its position (the same
field, extended), so no extrapolation cap is needed. The pressure is made consistent with
the fit (:func:`wall_fit_pressure_3d`): ``dp/dn`` from the wall-normal momentum balance
instead of ``rho0 g . n`` alone. Deposits keep the paper's treatment
(``fluid3d.deposit_prepare_3d``). The solver refuses this condition with deposition and on
random packs for now (a 4-bead pack at porosity 0.45 diverged at step 860 with it, where
the paper wall runs steadily): it is for cubic arrays and the channel.

Measured (docs/sph3d.md, "The second-order wall in 3-D"): plane Poiseuille exact to the
start-up transient; against the Stokes reference the simple-cubic, BCC and FCC errors are
1.1-2.4x smaller than the paper wall's and keep falling under refinement where those level
off; a step costs 20-25 % more.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from worker.sph.kernel import FAST, KIND_FLUID, KIND_WALL, wendland_w3
from worker.sph.neighbours import entry, separation3


@njit(cache=True, inline="always")
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric 3 x 3 system (Cramer); also its determinant."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    return ((c00 * b0 + c01 * b1 + c02 * b2) / det, (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det, det)


@njit(cache=True, inline="always")
def _own_distance(rx, ry, rz, sd_i, nx, ny, nz, kap):
    """Distance to wall ``i``'s own surface of the point ``r_i + r``: its sphere's centre is
    ``r_i - (R + sd_i) n_i`` with ``R = 2 / kappa`` (a plane where ``kappa = 0``). Not the
    point's own ``sd``, which is the distance to the *nearest* sphere and in a narrow gap
    belongs to the neighbouring grain."""
    if kap > 0.0:
        R = 2.0 / kap
        ox = rx + (R + sd_i) * nx
        oy = ry + (R + sd_i) * ny
        oz = rz + (R + sd_i) * nz
        return math.sqrt(ox * ox + oy * oy + oz * oz) - R
    return sd_i + nx * rx + ny * ry + nz * rz


@njit(cache=True, inline="always")
def _tangents(nx, ny, nz):
    """Two unit tangents completing ``n`` to a right-handed frame."""
    if abs(nx) < 0.6:
        ex, ey, ez = 1.0, 0.0, 0.0
    else:
        ex, ey, ez = 0.0, 1.0, 0.0
    t1x = ny * ez - nz * ey
    t1y = nz * ex - nx * ez
    t1z = nx * ey - ny * ex
    m = math.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
    t1x /= m
    t1y /= m
    t1z /= m
    return t1x, t1y, t1z, ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x


#: Relative determinant below which a fit drops its tangential terms (2-D's value).
FIT_COND_MIN = 0.2
#: Walls within this many dx of the surface take their own fit, deeper ones their
#: neighbours' (2-D's value; 1.5 and 2.5 moved BCC c = 0.4 K by under 0.2 %).
FIT_OWN_DEPTH = 1.0
#: Columns of the fit coefficients: tangential 1 (alpha, beta_1, beta_2, b), tangential 2
#: (alpha, beta_1, beta_2, b), normal (alpha, gamma_1, gamma_2).
FIT_COLUMNS = 11


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_velocity_3d(x, y, z, vx, vy, vz, P, vol, kind, sd, nsx, nsy, nsz, kappa, ptr,
                         idx, Lx, Ly, Lz, h, mu, rho0, gx, gy, gz, cond_min, rows, coef, nfit):
    """Pass 1: the fit (module docstring) of each grain wall in ``rows`` into ``coef``
    (:data:`FIT_COLUMNS` per row); ``nfit[i]`` = 3 (full fit), 1 (``alpha`` and ``b``
    only) or 0 (no fluid)."""
    h2 = h * h
    for r in prange(rows.size):
        i = rows[r]
        nfit[i] = 0
        for m in range(FIT_COLUMNS):
            coef[i, m] = 0.0
        nx_ = nsx[i]
        ny_ = nsy[i]
        nz_ = nsz[i]
        t1x, t1y, t1z, t2x, t2y, t2z = _tangents(nx_, ny_, nz_)
        kap = kappa[i]
        # One walk over the fluid neighbours gathers both fits' moments: the pressure plane
        # P = p0 + q1 tau1 + q2 tau2 + qn d (weighted least squares) and the velocity's, whose
        # right-hand sides need the b = (q - rho0 g) / (2 mu) of the pressure fit: their
        # d^2 parts are gathered apart (e1, e2, e3) and taken off once b is known.
        m00 = m01 = m02 = m03 = m11 = m12 = m13 = m22 = m23 = m33 = 0.0
        r0 = r1 = r2_ = r3 = 0.0
        # velocity: basis (phi, tau1 d, tau2 d), phi = d - kappa d^2 / 2 (tangential) or d
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        n00 = n01 = n02 = 0.0
        f10 = f11 = f12 = f20 = f21 = f22 = 0.0
        fn0 = fn1 = fn2 = 0.0
        e1 = e2 = e3 = 0.0
        nf = 0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            if kind[j] != KIND_FLUID:
                continue
            rx, ry, rz, rr = separation3(x[j], y[j], z[j], x[i], y[i], z[i], Lx, Ly, Lz)
            if rr >= h2:
                continue
            w = wendland_w3(math.sqrt(rr), h) * vol[j]
            a1 = t1x * rx + t1y * ry + t1z * rz
            a2 = t2x * rx + t2y * ry + t2z * rz
            d = _own_distance(rx, ry, rz, sd[i], nx_, ny_, nz_, kap)
            m00 += w
            m01 += w * a1
            m02 += w * a2
            m03 += w * d
            m11 += w * a1 * a1
            m12 += w * a1 * a2
            m13 += w * a1 * d
            m22 += w * a2 * a2
            m23 += w * a2 * d
            m33 += w * d * d
            r0 += w * P[j]
            r1 += w * P[j] * a1
            r2_ += w * P[j] * a2
            r3 += w * P[j] * d
            p0 = d - 0.5 * kap * d * d
            p1 = a1 * d
            p2 = a2 * d
            u1 = t1x * vx[j] + t1y * vy[j] + t1z * vz[j]
            u2 = t2x * vx[j] + t2y * vy[j] + t2z * vz[j]
            un = nx_ * vx[j] + ny_ * vy[j] + nz_ * vz[j]
            dd = w * d * d
            a00 += w * p0 * p0
            a01 += w * p0 * p1
            a02 += w * p0 * p2
            a11 += w * p1 * p1
            a12 += w * p1 * p2
            a22 += w * p2 * p2
            n00 += dd
            n01 += w * d * p1
            n02 += w * d * p2
            f10 += w * p0 * u1
            f11 += w * p1 * u1
            f12 += w * p2 * u1
            f20 += w * p0 * u2
            f21 += w * p1 * u2
            f22 += w * p2 * u2
            fn0 += w * d * un
            fn1 += w * p1 * un
            fn2 += w * p2 * un
            e1 += dd * p0
            e2 += dd * p1
            e3 += dd * p2
            nf += 1
        if not m00 > 0.0:
            continue
        # eliminate p0 (centred moments), solve for (q1, q2, qn); no gradient where the
        # fluid seen does not determine it
        c11 = m11 - m01 * m01 / m00
        c12 = m12 - m01 * m02 / m00
        c13 = m13 - m01 * m03 / m00
        c22 = m22 - m02 * m02 / m00
        c23 = m23 - m02 * m03 / m00
        c33 = m33 - m03 * m03 / m00
        s1, s2, _s3, det = _solve3(c11, c12, c13, c22, c23, c33, r1 - m01 * r0 / m00,
                                   r2_ - m02 * r0 / m00, r3 - m03 * r0 / m00)
        q1 = 0.0
        q2 = 0.0
        if c11 > 0.0 and c22 > 0.0 and c33 > 0.0 and det > cond_min * c11 * c22 * c33:
            q1 = s1
            q2 = s2
        b1 = 0.5 * (q1 - rho0 * (gx * t1x + gy * t1y + gz * t1z)) / mu
        b2 = 0.5 * (q2 - rho0 * (gx * t2x + gy * t2y + gz * t2z)) / mu
        # the tangential data less b d^2 (the velocity fits' right-hand sides)
        f10 -= b1 * e1
        f11 -= b1 * e2
        f12 -= b1 * e3
        f20 -= b2 * e1
        f21 -= b2 * e2
        f22 -= b2 * e3
        if not (a00 > 0.0 and n00 > 0.0):      # (m00 > 0: some fluid was seen)
            continue
        coef[i, 3] = b1
        coef[i, 7] = b2
        if nf >= 3 and a11 > 0.0 and a22 > 0.0:
            t0, t1, t2, det = _solve3(a00, a01, a02, a11, a12, a22, f10, f11, f12)
            u0, u1_, u2_, det2 = _solve3(a00, a01, a02, a11, a12, a22, f20, f21, f22)
            v0, v1, v2, det3 = _solve3(n00, n01, n02, a11, a12, a22, fn0, fn1, fn2)
            if det > cond_min * a00 * a11 * a22 and det3 > cond_min * n00 * a11 * a22:
                coef[i, 0] = t0
                coef[i, 1] = t1
                coef[i, 2] = t2
                coef[i, 4] = u0
                coef[i, 5] = u1_
                coef[i, 6] = u2_
                coef[i, 8] = v0
                coef[i, 9] = v1
                coef[i, 10] = v2
                nfit[i] = 3
                continue
        coef[i, 0] = f10 / a00
        coef[i, 4] = f20 / a00
        coef[i, 8] = fn0 / n00
        nfit[i] = 1


@njit(cache=True, inline="always")
def _fit_eval(coef, j, d, tau1, tau2, kap, nx_, ny_, nz_):
    """Wall ``j``'s fitted velocity (Cartesian) at depth ``d``, offsets ``tau`` in its frame."""
    t1x, t1y, t1z, t2x, t2y, t2z = _tangents(nx_, ny_, nz_)
    ph = d - 0.5 * kap * d * d
    u1 = coef[j, 0] * ph + (coef[j, 1] * tau1 + coef[j, 2] * tau2) * d + coef[j, 3] * d * d
    u2 = coef[j, 4] * ph + (coef[j, 5] * tau1 + coef[j, 6] * tau2) * d + coef[j, 7] * d * d
    un = (coef[j, 8] + coef[j, 9] * tau1 + coef[j, 10] * tau2) * d
    return (u1 * t1x + u2 * t2x + un * nx_, u1 * t1y + u2 * t2y + un * ny_,
            u1 * t1z + u2 * t2z + un * nz_)


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_apply_3d(x, y, z, kind, sd, nsx, nsy, nsz, kappa, ptr, idx, Lx, Ly, Lz, h,
                      d_own, rows, coef, nfit, vwx, vwy, vwz):
    """Pass 2: grain-wall velocities from the fits. A wall with the full fit within
    ``d_own`` of the surface takes its own at ``tau = 0``; a deeper one (whose fluid is a
    thin sliver at the edge of its kernel) the kernel-weighted mean of its shallow
    neighbours' full fits, each evaluated at its position in that neighbour's frame (as
    2-D's :func:`wall_fit.wall_fit_apply`); failing both, its own one-term fit; walls without
    fluid or fits keep the velocity they had. ``rows``: the grain walls."""
    h2 = h * h
    for r in prange(rows.size):
        i = rows[r]
        d = sd[i]
        if nfit[i] == 3 and d > -d_own:
            vwx[i], vwy[i], vwz[i] = _fit_eval(coef, i, d, 0.0, 0.0, kappa[i], nsx[i], nsy[i],
                                               nsz[i])
            continue
        sw = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            if kind[j] != KIND_WALL or nfit[j] != 3 or not sd[j] > -d_own:
                continue
            rx, ry, rz, rr = separation3(x[i], y[i], z[i], x[j], y[j], z[j], Lx, Ly, Lz)
            if rr >= h2:
                continue
            w = wendland_w3(math.sqrt(rr), h)
            t1x, t1y, t1z, t2x, t2y, t2z = _tangents(nsx[j], nsy[j], nsz[j])
            dj = _own_distance(rx, ry, rz, sd[j], nsx[j], nsy[j], nsz[j], kappa[j])
            ux, uy, uz = _fit_eval(coef, j, dj, t1x * rx + t1y * ry + t1z * rz,
                                   t2x * rx + t2y * ry + t2z * rz, kappa[j], nsx[j], nsy[j],
                                   nsz[j])
            sw += w
            sx += w * ux
            sy += w * uy
            sz += w * uz
        if sw > 0.0:
            vwx[i] = sx / sw
            vwy[i] = sy / sw
            vwz[i] = sz / sw
        elif nfit[i] > 0:
            vwx[i], vwy[i], vwz[i] = _fit_eval(coef, i, d, 0.0, 0.0, kappa[i], nsx[i], nsy[i],
                                               nsz[i])


def surface_curvature(centres: np.ndarray, radii: np.ndarray, L: float, x: np.ndarray,
                      y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``2 / R`` of the sphere nearest each point (minimum image): the mean curvature the
    fit's ``d^2`` term needs."""
    best = np.full(x.size, np.inf)
    out = np.zeros(x.size)
    for c, r in zip(centres, radii):
        d = np.stack([x - c[0], y - c[1], z - c[2]])
        d -= L * np.round(d / L)
        s = np.sqrt((d * d).sum(0)) - r
        closer = s < best
        best[closer] = s[closer]
        out[closer] = 2.0 / r
    return out


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_pressure_3d(x, y, z, P, vol, kind, sd, nsx, nsy, nsz, kappa, ptr, idx, Lx, Ly,
                         Lz, h, mu, rho0, gx, gy, gz, coef, nfit, cond_min, rows, pcoef):
    """The pressure condition consistent with the fitted wall, pass 1 (2-D's
    :func:`wall_fit.wall_fit_pressure` before it went to third order): the wall-normal
    momentum balance on a no-slip surface gives
    ``dp/dn = rho0 g . n + mu (lap u) . n = rho0 g . n - mu (beta_11 + beta_22)`` (the
    normal velocity grows as ``-(beta_11 + beta_22) d^2 / 2`` by continuity), and each
    fitted wall fits ``P = a + c_1 tau_1 + c_2 tau_2 + (dp/dn) d`` to its fluid
    neighbours' pressures: ``pcoef[i] = (a, c_1, c_2, dp/dn)`` for the walls in ``rows``."""
    h2 = h * h
    for r in prange(rows.size):
        i = rows[r]
        for m in range(4):
            pcoef[i, m] = 0.0
        if nfit[i] == 0:
            continue
        nx_ = nsx[i]
        ny_ = nsy[i]
        nz_ = nsz[i]
        t1x, t1y, t1z, t2x, t2y, t2z = _tangents(nx_, ny_, nz_)
        dpdn = rho0 * (gx * nx_ + gy * ny_ + gz * nz_) - mu * (coef[i, 1] + coef[i, 6])
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        r0 = r1 = r2_ = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            if kind[j] != KIND_FLUID:
                continue
            rx, ry, rz, rr = separation3(x[j], y[j], z[j], x[i], y[i], z[i], Lx, Ly, Lz)
            if rr >= h2:
                continue
            w = wendland_w3(math.sqrt(rr), h) * vol[j]
            a1 = t1x * rx + t1y * ry + t1z * rz
            a2 = t2x * rx + t2y * ry + t2z * rz
            pr = P[j] - dpdn * _own_distance(rx, ry, rz, sd[i], nx_, ny_, nz_, kappa[i])
            m00 += w
            m01 += w * a1
            m02 += w * a2
            m11 += w * a1 * a1
            m12 += w * a1 * a2
            m22 += w * a2 * a2
            r0 += w * pr
            r1 += w * pr * a1
            r2_ += w * pr * a2
        if not m00 > 0.0:
            continue
        pcoef[i, 0] = r0 / m00
        if nfit[i] == 3 and m11 > 0.0 and m22 > 0.0:
            a, c1, c2, det = _solve3(m00, m01, m02, m11, m12, m22, r0, r1, r2_)
            if det > cond_min * m00 * m11 * m22:
                pcoef[i, 0] = a
                pcoef[i, 1] = c1
                pcoef[i, 2] = c2
        pcoef[i, 3] = dpdn


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_pressure_apply_3d(x, y, z, P, kind, sd, nsx, nsy, nsz, kappa, ptr, idx, Lx, Ly,
                               Lz, h, nfit, d_own, rows, pcoef):
    """Pass 2: grain-wall pressures ``a + (dp/dn) sd`` from their own fits (shallow walls
    with the full fit) or their shallow neighbours' fits at their position (deeper ones),
    as :func:`wall_fit_apply_3d`; walls with neither keep the Neumann sweeps' value."""
    h2 = h * h
    for r in prange(rows.size):
        i = rows[r]
        d = sd[i]
        if nfit[i] == 3 and d > -d_own:
            P[i] = pcoef[i, 0] + pcoef[i, 3] * d
            continue
        sw = 0.0
        sp = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = entry(idx, k)
            if kind[j] != KIND_WALL or nfit[j] != 3 or not sd[j] > -d_own:
                continue
            rx, ry, rz, rr = separation3(x[i], y[i], z[i], x[j], y[j], z[j], Lx, Ly, Lz)
            if rr >= h2:
                continue
            w = wendland_w3(math.sqrt(rr), h)
            t1x, t1y, t1z, t2x, t2y, t2z = _tangents(nsx[j], nsy[j], nsz[j])
            sw += w
            dj = _own_distance(rx, ry, rz, sd[j], nsx[j], nsy[j], nsz[j], kappa[j])
            sp += w * (pcoef[j, 0] + pcoef[j, 1] * (t1x * rx + t1y * ry + t1z * rz)
                       + pcoef[j, 2] * (t2x * rx + t2y * ry + t2z * rz) + pcoef[j, 3] * dj)
        if sw > 0.0:
            P[i] = sp / sw
        elif nfit[i] > 0:
            P[i] = pcoef[i, 0] + pcoef[i, 3] * d
