"""No-slip and pressure on the grain surface to third order: the fitted wall condition (2-D).

With ``wall_condition = "surface"`` every grain-wall particle carries the velocity and the
pressure of the fluid's flow extended into the grain by a local expansion of no-slip Stokes
flow about the surface point below it, fitted (weighted least squares, weights ``W w``) to its
fluid neighbours; the fluid's operators then see the flow continued through the surface, so
the no-slip condition sits on the surface itself (not at the wall particles, as with the
paper's (11) in :mod:`worker.sph.walls`).

The expansion, in the frame of wall particle ``i`` (normal ``n``, tangent ``t``; ``d`` the
exact distance of a point from the surface, ``tau = t . (r - r_i)``; ``k = 1/R`` the surface
curvature; ``f = rho0 g`` the body force), is that of the polar Stokes and continuity
equations solved order by order about the wall point, with the wall shear ``alpha + beta s +
gamma s^2`` and the wall pressure ``p0 + p1 s + p2 s^2`` along the arc ``s`` as its data
(``b = (p1 - f_t) / (2 mu)``, ``q = p2 / mu``)::

    u_t = alpha (d - k d^2/2 + k^2 d^3/2 - k^2 d tau^2/2) + beta (d tau - 2 k d^2 tau)
          + gamma (d tau^2 - 2 d^3/3) + b (d^2 - 2 k d^3/3) + q d^2 tau + k f_n d^2 tau / (2 mu)
    u_n = alpha (-k d tau + 3 k^2 d^2 tau/2) + beta (-d^2/2 + 2 k d^3/3 - k d tau^2)
          - gamma d^2 tau - b k d^2 tau - q d^3/3 - k f_n d^3 / (6 mu)
    p   = p0 + p1 (tau - k d tau + k^2 d^2 tau + k^2 tau^3/6) + p2 (tau^2 - d^2 + k d^3 - 2 k d tau^2)
          + f_n (d - k d^2/2 + k^2 d^3/2 - k^2 d tau^2/2) + f_t (k d tau - 3 k^2 d^2 tau/2)
          - mu beta (d - k d^2/2 + k^2 d^3/3) - mu gamma (2 d tau - 3 k d^2 tau)

complete to third order in ``(tau, d)`` for the velocity (fourth-order data, ``p3`` and the
shear's ``s^3`` term, left out). ``u_t`` and ``u_n`` are components in the fixed frame of
``i``, not the local polar frame, which is where ``-k d tau`` in ``u_n`` comes from.
Through second order it is the expansion the project fitted before 2026-12-23 (terms ``d``,
``tau d``, ``d^2``); the third-order terms matter where a throat is a few kernel radii wide
(docs/sph-validation.md, "Third-order wall fit").

Fitted: ``alpha, beta, gamma`` to the neighbours' tangential velocities, with ``b`` known;
``p0, p1, p2`` to their pressures, with the velocity's part known; and a correction ``a_n d +
b_n tau d`` of the normal component, fitted to what the expansion leaves of it. The two fits
need each other's data, so :class:`worker.sph.integrator.Solver` fits the velocity with
``p1`` from a plain quadratic fit of the pressures (which, lacking the expansion's ``d tau``
term, is off by ``O(h)``), then the pressure, then the velocity again with the pressure's own
``p1``. The velocity's ``q`` term is left out (``q = 0``), though the expansion has it: fed
the fitted ``p2``, K at S/dx = 60 read 0.15-0.4 % higher at c = 0.6-0.65, and a wide lattice
at S/dx = 100 overshot by 140 % in its start-up before settling (docs/sph-validation.md,
"Third-order wall fit"). Deposits have no analytic surface: each fits a plane
(``k = 0``) half a spacing before its nearest fluid neighbour, with the second-order terms only.
A fit drops its highest terms where the fluid seen does not determine them (scaled
determinant under ``cond_min``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from worker.sph.kernel import FAST, KIND_DEPOSIT, KIND_FLUID, KIND_WALL, wendland_w
from worker.sph.neighbours import entry, separation

#: Columns of ``coef``: alpha, beta, b, a_n, b_n, gamma, q, f_n / mu.
FIT_COLUMNS = 8
#: Columns of ``pcoef``: p0, p1, p2 and how many of them the fluid seen determined.
PFIT_COLUMNS = 4


@njit(cache=True, inline="always")
def _basis_t(d, tau, k):
    """The tangential velocity's fitted basis: ``alpha``, ``beta``, ``gamma`` terms."""
    return (d - 0.5 * k * d * d + 0.5 * k * k * d * d * d - 0.5 * k * k * d * tau * tau,
            d * tau - 2.0 * k * d * d * tau,
            d * tau * tau - 2.0 * d * d * d / 3.0)


@njit(cache=True, inline="always")
def _known_t(b, q, fnm, d, tau, k):
    """The tangential velocity's part set by the pressure and the body force."""
    return b * (d * d - 2.0 * k * d * d * d / 3.0) + q * d * d * tau + 0.5 * k * fnm * d * d * tau


@njit(cache=True, inline="always")
def _known_n(al, be, ga, b, q, fnm, d, tau, k):
    """The normal velocity's part the expansion sets (all of it but the fitted correction)."""
    return (al * (-k * d * tau + 1.5 * k * k * d * d * tau)
            + be * (-0.5 * d * d + 2.0 * k * d * d * d / 3.0 - k * d * tau * tau)
            - ga * d * d * tau - b * k * d * d * tau - q * d * d * d / 3.0
            - k * fnm * d * d * d / 6.0)


@njit(cache=True, inline="always")
def model_velocity(coef, j, d, tau, k):
    """``(u_t, u_n)`` of fit ``j`` at ``(tau, d)`` in its frame (the expansion above)."""
    al, be, b, an, bn, ga, q, fnm = (coef[j, 0], coef[j, 1], coef[j, 2], coef[j, 3], coef[j, 4],
                                     coef[j, 5], coef[j, 6], coef[j, 7])
    p1, p2, p3 = _basis_t(d, tau, k)
    ut = al * p1 + be * p2 + ga * p3 + _known_t(b, q, fnm, d, tau, k)
    un = _known_n(al, be, ga, b, q, fnm, d, tau, k) + an * d + bn * tau * d
    return ut, un


@njit(cache=True, inline="always")
def _known_p(be, ga, fn, ft, mu, d, tau, k):
    """The pressure's part set by the wall shear and the body force."""
    return (fn * (d - 0.5 * k * d * d + 0.5 * k * k * d * d * d - 0.5 * k * k * d * tau * tau)
            + ft * (k * d * tau - 1.5 * k * k * d * d * tau)
            - mu * be * (d - 0.5 * k * d * d + k * k * d * d * d / 3.0)
            - mu * ga * (2.0 * d * tau - 3.0 * k * d * d * tau))


@njit(cache=True, inline="always")
def _basis_p(d, tau, k):
    """The pressure's fitted basis: ``p0``, ``p1``, ``p2`` terms."""
    return (1.0, tau - k * d * tau + k * k * d * d * tau + k * k * tau * tau * tau / 6.0,
            tau * tau - d * d + k * d * d * d - 2.0 * k * d * tau * tau)


@njit(cache=True, inline="always")
def own_distance(rx, ry, nx_, ny_, sd_i, k):
    """Distance of the point ``r_i + (rx, ry)`` from the surface of wall particle ``i``'s own
    grain (normal ``n``, depth ``sd_i`` < 0, curvature ``k``; a plane where ``k = 0``).

    Not the point's own ``sd``, which is the distance to *its* nearest grain: where a throat is
    narrower than two kernel radii a wall sees fluid beyond the throat's middle, nearer the
    grain across, and the expansion about this wall needs the distance to this one."""
    if k == 0.0:
        return nx_ * rx + ny_ * ry + sd_i
    R = 1.0 / k
    a = R + sd_i
    return math.sqrt((rx + a * nx_) ** 2 + (ry + a * ny_) ** 2) - R


@njit(cache=True, inline="always")
def fit_point(x, y, vol, kind, sd, idx, kk, i, nx_, ny_, s_i, dep, k, Lx, Ly, h):
    """List entry ``kk`` of wall particle ``i`` as a point of its fits: ``(takes_part, j, w, d,
    tau)``, the neighbour, its weight ``W w``, its distance from ``i``'s surface (a
    deposit's: from its plane at depth ``s_i``) and its tangential offset; it takes no part
    if it is not fluid, beyond ``h`` or behind a deposit's plane."""
    j = entry(idx, kk)
    if kind[j] != KIND_FLUID:
        return False, j, 0.0, 0.0, 0.0
    rx, ry, r2 = separation(x[j], y[j], x[i], y[i], Lx, Ly)
    if r2 >= h * h:
        return False, j, 0.0, 0.0, 0.0
    d = nx_ * rx + ny_ * ry - s_i if dep else own_distance(rx, ry, nx_, ny_, sd[i], k)
    if dep and not d > 0.0:
        return False, j, 0.0, 0.0, 0.0
    return True, j, wendland_w(math.sqrt(r2), h) * vol[j], d, -ny_ * rx + nx_ * ry


@njit(cache=True, inline="always")
def add_to_normal(A, rhs, phi, m, w, value):
    """One point of a weighted least-squares fit of ``value`` by the basis ``phi[:m]``."""
    for a in range(m):
        rhs[a] += w * phi[a] * value
        for c in range(m):
            A[a, c] += w * phi[a] * phi[c]


@njit(cache=True)
def solve_normal(A, rhs, m, cond_min, out):
    """Least squares from its normal equations ``A[:m, :m] x = rhs[:m]`` (Gaussian elimination
    on the diagonally scaled system); False (``out`` untouched) when the scaled determinant is
    under ``cond_min``, i.e. the data do not determine all ``m`` terms."""
    M = np.empty((m, m + 1))
    sc = np.empty(m)
    for a in range(m):
        if not A[a, a] > 0.0:
            return False
        sc[a] = 1.0 / math.sqrt(A[a, a])
    for a in range(m):
        for b in range(m):
            M[a, b] = A[a, b] * sc[a] * sc[b]
        M[a, m] = rhs[a] * sc[a]
    det = 1.0
    for c in range(m):
        piv = c
        for r in range(c + 1, m):
            if abs(M[r, c]) > abs(M[piv, c]):
                piv = r
        if piv != c:
            for b in range(m + 1):
                M[c, b], M[piv, b] = M[piv, b], M[c, b]
        det *= M[c, c]
        if M[c, c] == 0.0:
            return False
        for r in range(c + 1, m):
            f = M[r, c] / M[c, c]
            for b in range(c, m + 1):
                M[r, b] -= f * M[c, b]
    if not abs(det) > cond_min:
        return False
    for c in range(m - 1, -1, -1):
        v = M[c, m]
        for b in range(c + 1, m):
            v -= M[c, b] * out[b]
        out[c] = v / M[c, c]
    for c in range(m):
        out[c] *= sc[c]
    return True


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_velocity(x, y, vx, vy, P, vol, kind, sd, nsx, nsy, ptr, idx, Lx, Ly, h, dx, kappa, mu,
                      rho0, gx, gy, cond_min, fit_deposits, coef, nfit_out, dsurf, pcoef,
                      with_pfit):
    """Each grain wall's (and deposit's) velocity fit, ``coef[i]`` (:data:`FIT_COLUMNS`).

    ``b`` takes the pressure gradient along the wall, ``p1``, from ``pcoef[i]`` where
    ``with_pfit`` and that row holds a pressure fit with ``p1`` (:func:`wall_fit_pressure`,
    the solver's second pass), else from a quadratic fit ``p0 + p1 tau + p_n d + p2 (tau^2 -
    d^2)`` of the fluid neighbours' pressures (its ``p2`` is there only to keep ``p1`` clear of
    the curvature; ``q`` is 0, see the module's text).
    ``nfit_out[i]``: 2 where at least ``alpha`` and ``beta`` were fitted, 1 where only
    ``alpha``, 0 without fluid. A deposit's depth below its plane goes to ``dsurf[i]``.
    """
    n = x.size
    h2 = h * h
    for i in prange(n):
        nfit_out[i] = 0
        for m in range(FIT_COLUMNS):
            coef[i, m] = 0.0
        dep = kind[i] == KIND_DEPOSIT
        if not (kind[i] == KIND_WALL or (dep and fit_deposits)):
            continue
        nx_ = nsx[i]
        ny_ = nsy[i]
        tx_ = -ny_
        ty_ = nx_
        k = 0.0 if dep else kappa
        third = not dep
        s_i = 0.0
        if dep:
            emin = np.inf
            for kk in range(ptr[i], ptr[i + 1]):
                j = entry(idx, kk)
                if kind[j] != KIND_FLUID:
                    continue
                rx, ry, r2 = separation(x[j], y[j], x[i], y[i], Lx, Ly)
                if r2 < h2:
                    emin = min(emin, nx_ * rx + ny_ * ry)
            s_i = max(emin - 0.5 * dx, 0.5 * dx) if emin < np.inf else 0.5 * dx
            dsurf[i] = s_i
        fn = rho0 * (gx * nx_ + gy * ny_)
        ft = rho0 * (gx * tx_ + gy * ty_)
        A = np.zeros((4, 4))
        r = np.zeros(4)
        sol = np.zeros(4)
        p1 = 0.0
        if third and with_pfit and pcoef[i, 3] >= 2.0:   # the second pass: the pressure's own fit
            p1 = pcoef[i, 1]
        else:
            mp = 4 if third else 3
            nf = 0
            for kk in range(ptr[i], ptr[i + 1]):
                ok, j, w, d, tau = fit_point(x, y, vol, kind, sd, idx, kk, i, nx_, ny_, s_i, dep,
                                             k, Lx, Ly, h)
                if not ok:
                    continue
                phi = (1.0, tau, d, tau * tau - d * d)
                add_to_normal(A, r, phi, mp, w, P[j])
                nf += 1
            if nf == 0:
                continue
            if third and solve_normal(A, r, 4, cond_min, sol):
                p1 = sol[1]
            elif solve_normal(A, r, 3, cond_min, sol):
                p1 = sol[1]
        b = 0.5 * (p1 - ft) / mu
        q = 0.0   # the pressure's curvature along the wall is left out: see the module's text
        fnm = fn / mu if third else 0.0
        # tangential velocity: alpha, beta (, gamma)
        A[:, :] = 0.0
        r[:] = 0.0
        for kk in range(ptr[i], ptr[i + 1]):
            ok, j, w, d, tau = fit_point(x, y, vol, kind, sd, idx, kk, i, nx_, ny_, s_i, dep,
                                         k, Lx, Ly, h)
            if not ok:
                continue
            phi = _basis_t(d, tau, k)
            ut = tx_ * vx[j] + ty_ * vy[j] - _known_t(b, q, fnm, d, tau, k)
            add_to_normal(A, r, phi, 3, w, ut)
        al = 0.0
        be = 0.0
        ga = 0.0
        if third and solve_normal(A, r, 3, cond_min, sol):
            al, be, ga = sol[0], sol[1], sol[2]
            nfit_out[i] = 2
        elif solve_normal(A, r, 2, cond_min, sol):
            al, be = sol[0], sol[1]
            nfit_out[i] = 2
        elif A[0, 0] > 0.0:
            al = r[0] / A[0, 0]
            nfit_out[i] = 1
        else:
            continue
        if nfit_out[i] == 1:
            fnm = 0.0
        # normal velocity: the expansion's part, plus a_n d + b_n tau d fitted to the rest
        A[:, :] = 0.0
        r[:] = 0.0
        for kk in range(ptr[i], ptr[i + 1]):
            ok, j, w, d, tau = fit_point(x, y, vol, kind, sd, idx, kk, i, nx_, ny_, s_i, dep,
                                         k, Lx, Ly, h)
            if not ok:
                continue
            un = nx_ * vx[j] + ny_ * vy[j] - _known_n(al, be, ga, b, q, fnm, d, tau, k)
            phi = (d, tau * d)
            add_to_normal(A, r, phi, 2, w, un)
        an = 0.0
        bn = 0.0
        if nfit_out[i] == 2 and solve_normal(A, r, 2, cond_min, sol):
            an, bn = sol[0], sol[1]
        elif A[0, 0] > 0.0:
            an = r[0] / A[0, 0]
        coef[i, 0] = al
        coef[i, 1] = be
        coef[i, 2] = b
        coef[i, 3] = an
        coef[i, 4] = bn
        coef[i, 5] = ga
        coef[i, 6] = q
        coef[i, 7] = fnm


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_apply(x, y, vx, vy, kind, sd, nsx, nsy, ptr, idx, Lx, Ly, h, kappa, coef, nfit, d_own,
                   fit_deposits, dsurf, vwx, vwy):
    """Each grain wall's (and deposit's) velocity from the fits.

    A particle with the full fit evaluates its own at ``tau = 0``; one deeper in the solid,
    whose fluid is too thin a sliver to fit the tangential terms, takes the kernel-weighted
    mean of its neighbours' full fits (grain walls from grain walls, deposits from deposits),
    each evaluated at its position in that neighbour's frame (the same field, extended).
    Without any full fit nearby it keeps its own one-term fit. A deposit still coming to rest
    after capture (non-zero own velocity) keeps that velocity.
    """
    n = x.size
    h2 = h * h
    for i in prange(n):
        ki = kind[i]
        dep = ki == KIND_DEPOSIT
        if not (ki == KIND_WALL or (dep and fit_deposits)):
            continue
        if dep and (vx[i] != 0.0 or vy[i] != 0.0):
            continue
        k = 0.0 if dep else kappa
        d = -dsurf[i] if dep else sd[i]
        if nfit[i] == 2 and d > -d_own:
            ut, un = model_velocity(coef, i, d, 0.0, k)
            vwx[i] = -nsy[i] * ut + nsx[i] * un
            vwy[i] = nsx[i] * ut + nsy[i] * un
            continue
        sw = 0.0
        sx = 0.0
        sy = 0.0
        for kk in range(ptr[i], ptr[i + 1]):
            j = entry(idx, kk)
            if kind[j] != ki or nfit[j] != 2:
                continue
            if not (-dsurf[j] if dep else sd[j]) > -d_own:
                continue
            rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
            if r2 >= h2:
                continue
            w = wendland_w(math.sqrt(r2), h)
            tau = -nsy[j] * rx + nsx[j] * ry
            dj = nsx[j] * rx + nsy[j] * ry - dsurf[j] if dep else d
            ut, un = model_velocity(coef, j, dj, tau, k)
            sw += w
            sx += w * (-nsy[j] * ut + nsx[j] * un)
            sy += w * (nsx[j] * ut + nsy[j] * un)
        if sw > 0.0:
            vwx[i] = sx / sw
            vwy[i] = sy / sw
        elif nfit[i] == 1:
            ut, un = model_velocity(coef, i, d, 0.0, k)
            vwx[i] = -nsy[i] * ut + nsx[i] * un
            vwy[i] = nsx[i] * ut + nsy[i] * un
        elif not dep:
            vwx[i] = 0.0
            vwy[i] = 0.0


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_pressure(x, y, P, vol, kind, sd, nsx, nsy, ptr, idx, Lx, Ly, h, mu, rho0, gx, gy,
                      kappa, coef, nfit, cond_min, pcoef):
    """The pressure fit: ``p0, p1, p2`` of each grain wall fitted to its fluid neighbours'
    pressures, the expansion's part set by the wall shear (``coef``) and the body force known;
    ``pcoef[i] = (p0, p1, p2, terms fitted)`` (fewer where the fluid seen does not determine
    them). The wall-normal momentum balance is in that known part: ``dp/dn = f_n - mu beta``
    on the surface, where (9) with the kernel average has only the body force."""
    n = x.size
    for i in prange(n):
        for m in range(PFIT_COLUMNS):
            pcoef[i, m] = 0.0
        if kind[i] != KIND_WALL or nfit[i] == 0:
            continue
        nx_ = nsx[i]
        ny_ = nsy[i]
        tx_ = -ny_
        ty_ = nx_
        fn = rho0 * (gx * nx_ + gy * ny_)
        ft = rho0 * (gx * tx_ + gy * ty_)
        be = coef[i, 1]
        ga = coef[i, 5]
        A = np.zeros((3, 3))
        r = np.zeros(3)
        sol = np.zeros(3)
        for kk in range(ptr[i], ptr[i + 1]):
            ok, j, w, d, tau = fit_point(x, y, vol, kind, sd, idx, kk, i, nx_, ny_, 0.0, False,
                                         kappa, Lx, Ly, h)
            if not ok:
                continue
            phi = _basis_p(d, tau, kappa)
            pr = P[j] - _known_p(be, ga, fn, ft, mu, d, tau, kappa)
            add_to_normal(A, r, phi, 3, w, pr)
        if not A[0, 0] > 0.0:
            continue
        if nfit[i] == 2 and solve_normal(A, r, 3, cond_min, sol):
            pcoef[i, 0], pcoef[i, 1], pcoef[i, 2], pcoef[i, 3] = sol[0], sol[1], sol[2], 3.0
        elif nfit[i] == 2 and solve_normal(A, r, 2, cond_min, sol):
            pcoef[i, 0], pcoef[i, 1], pcoef[i, 3] = sol[0], sol[1], 2.0
        else:
            pcoef[i, 0], pcoef[i, 3] = r[0] / A[0, 0], 1.0


@njit(cache=True, inline="always")
def _model_p(pcoef, coef, j, d, tau, k, mu, rho0, gx, gy, nx_, ny_):
    fn = rho0 * (gx * nx_ + gy * ny_)
    ft = rho0 * (-gx * ny_ + gy * nx_)
    b0, b1, b2 = _basis_p(d, tau, k)
    return (pcoef[j, 0] * b0 + pcoef[j, 1] * b1 + pcoef[j, 2] * b2
            + _known_p(coef[j, 1], coef[j, 5], fn, ft, mu, d, tau, k))


@njit(cache=True, parallel=True, fastmath=FAST)
def wall_fit_pressure_apply(x, y, P, kind, sd, nsx, nsy, ptr, idx, Lx, Ly, h, mu, rho0, gx, gy,
                            kappa, coef, nfit, d_own, pcoef):
    """Grain-wall pressures from the fits (deep walls: their neighbours' fits, as
    :func:`wall_fit_apply`); other particles untouched."""
    n = x.size
    h2 = h * h
    for i in prange(n):
        if kind[i] != KIND_WALL:
            continue
        d = sd[i]
        if nfit[i] == 2 and d > -d_own:
            P[i] = _model_p(pcoef, coef, i, d, 0.0, kappa, mu, rho0, gx, gy, nsx[i], nsy[i])
            continue
        sw = 0.0
        sp = 0.0
        for kk in range(ptr[i], ptr[i + 1]):
            j = entry(idx, kk)
            if kind[j] != KIND_WALL or nfit[j] != 2 or not sd[j] > -d_own:
                continue
            rx, ry, r2 = separation(x[i], y[i], x[j], y[j], Lx, Ly)
            if r2 >= h2:
                continue
            w = wendland_w(math.sqrt(r2), h)
            tau = -nsy[j] * rx + nsx[j] * ry
            sw += w
            sp += w * _model_p(pcoef, coef, j, d, tau, kappa, mu, rho0, gx, gy, nsx[j], nsy[j])
        if sw > 0.0:
            P[i] = sp / sw
        elif nfit[i] > 0:
            P[i] = _model_p(pcoef, coef, i, d, 0.0, kappa, mu, rho0, gx, gy, nsx[i], nsy[i])
