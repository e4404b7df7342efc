"""Compiled variable-order BDF integrator for the layer (the compiled engine's stepper).

The algorithm is that of scipy's ``BDF`` (variable order 1-5 on the quasi-constant
step size with NDF corrections, modified Newton iterations, an error estimate
from the last difference, step and order selection, and the backward-difference
interpolant as dense output), transcribed step for step, with the model's
analytic Jacobian and the O(N) bordered-tridiagonal solve of
:mod:`stz_core.kernels` in place of SuperLU.

The integrator's whole state lives in arrays (``D``, ``fs``, ``iv`` and the
Jacobian and factor workspaces) so that it can run in chunks of steps: the
Python side gets control back between chunks (progress reports, cancellation).
Inputs on a piece are linear in time: strain_rate = g0 + gs (t - tg),
rho = max(0, r0 + rs (t - tg)), as :meth:`stz_core.loading.LoadingHistory.piece`.
"""

from __future__ import annotations

import math

import numpy as np

from . import detmath, kernels, numba_cache
from .bdf_state import (  # noqa: F401  (the layout of the state arrays, re-exported)
    F_ATOL,
    F_G0,
    F_GS,
    F_H,
    F_NEWTON_TOL,
    F_R0,
    F_RS,
    F_RTOL,
    F_T,
    F_TBOUND,
    F_TG,
    F_TOLD,
    FINISHED,
    I_EVAL_STOP,
    I_JAC_STALE,
    I_KEVAL,
    I_LU,
    I_NEQ,
    I_NFEV,
    I_NJEV,
    I_NLU,
    I_NSTEPS,
    I_ORDER,
    I_STATUS,
    MAX_ORDER,
    N_F,
    N_I,
    NOT_FINITE,
    RUNNING,
    TOO_SMALL_STEP,
)

njit = numba_cache.njit

NEWTON_MAXITER = 4
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
EPS = float(np.finfo(float).eps)

_KAPPA = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
GAMMA = np.concatenate(([0.0], np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))
ALPHA = (1.0 - _KAPPA) * GAMMA
ERROR_CONST = _KAPPA * GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)


@njit
def _inputs(fs: np.ndarray, t: float):
    g = fs[F_G0] + fs[F_GS] * (t - fs[F_TG])
    r = max(0.0, fs[F_R0] + fs[F_RS] * (t - fs[F_TG]))
    return g, r


@njit
def _norm(v: np.ndarray, inv_scale: np.ndarray) -> float:
    """RMS norm of v / scale, given 1 / scale."""
    s = 0.0
    for i in range(v.size):
        q = v[i] * inv_scale[i]
        s += q * q
    return math.sqrt(s / v.size)


@njit
def _compute_R(order: int, factor: float, R: np.ndarray) -> None:
    """scipy's compute_R into R[:order+1, :order+1]: cumulative products down the columns."""
    for j in range(order + 1):
        R[0, j] = 1.0
    for i in range(1, order + 1):
        R[i, 0] = 0.0
        for j in range(1, order + 1):
            R[i, j] = R[i - 1, j] * (i - 1 - factor * j) / i


@njit
def change_D(D: np.ndarray, order: int, factor: float, work: np.ndarray) -> None:
    """Rescale the differences to a new step size (h_new = factor h); ``work`` is
    (order + 1 + 3 * 6, n) scratch."""
    R = work[-6:, :6]
    U = work[-12:-6, :6]
    RU = work[-18:-12, :6]
    _compute_R(order, factor, R)
    _compute_R(order, 1.0, U)
    for i in range(order + 1):
        for j in range(order + 1):
            s = 0.0
            for k in range(order + 1):
                s += R[i, k] * U[k, j]
            RU[i, j] = s
    n = D.shape[1]
    for i in range(order + 1):
        # work[i] = sum_k RU[k, i] D[k], the terms added in order of k
        for j in range(n):
            work[i, j] = 0.0
        for k in range(order + 1):
            r = RU[k, i]
            for j in range(n):
                work[i, j] += r * D[k, j]
    for i in range(order + 1):
        for j in range(n):
            D[i, j] = work[i, j]


@njit
def _fun(fs, iv, x, t, c, g, out):
    iv[I_NFEV] += 1
    sr, rho = _inputs(fs, t)
    kernels.rhs(x, sr, rho, c, g, out)


@njit
def _jac(fs, iv, x, t, c, w, jac):
    iv[I_NJEV] += 1
    sr, rho = _inputs(fs, t)
    kernels.jacobian(x, sr, rho, c, w, jac)


@njit
def init(x0, t0, t_bound, first_step, rtol, atol, inputs, c, D, fs, iv, jac, w, g):
    """Start an integration of x' = f(t, x) from (t0, x0) to t_bound.

    ``first_step`` <= 0 selects the initial step as scipy does; ``inputs`` is
    (g0, gs, tg, r0, rs).
    """
    n3 = x0.size
    fs[F_T] = t0
    fs[F_TOLD] = t0
    fs[F_TBOUND] = t_bound
    fs[F_RTOL] = rtol
    fs[F_ATOL] = atol
    fs[F_NEWTON_TOL] = max(10.0 * EPS / rtol, min(0.03, math.sqrt(rtol)))
    fs[F_G0], fs[F_GS], fs[F_TG], fs[F_R0], fs[F_RS] = inputs[0], inputs[1], inputs[2], inputs[3], inputs[4]
    iv[:] = 0
    f0 = np.empty(n3)
    _fun(fs, iv, x0, t0, c, g, f0)
    if first_step > 0.0:
        h_abs = first_step
    else:
        # scipy.integrate._ivp.common.select_initial_step, order 1
        interval = abs(t_bound - t0)
        scale = np.empty(n3)
        for i in range(n3):
            scale[i] = 1.0 / (atol + abs(x0[i]) * rtol)
        d0 = _norm(x0, scale)
        d1 = _norm(f0, scale)
        if d0 < 1e-5 or d1 < 1e-5:
            h0 = 1e-6
        else:
            h0 = 0.01 * d0 / d1
        h0 = min(h0, interval)
        x1 = x0 + h0 * f0
        f1 = np.empty(n3)
        _fun(fs, iv, x1, t0 + h0, c, g, f1)
        d2 = _norm(f1 - f0, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = math.sqrt(0.01 / max(d1, d2))
        h_abs = min(100.0 * h0, h1, interval)
    fs[F_H] = h_abs
    start_finite = math.isfinite(h_abs) and h_abs > 0.0
    for i in range(n3):
        start_finite &= math.isfinite(f0[i])
    D[:, :] = 0.0
    D[0, :] = x0
    for i in range(n3):
        D[1, i] = f0[i] * h_abs
    iv[I_ORDER] = 1
    iv[I_NEQ] = 0
    iv[I_LU] = 0
    iv[I_STATUS] = RUNNING if start_finite else NOT_FINITE
    if start_finite:
        _jac(fs, iv, x0, t0, c, w, jac)


@njit
def _dense(D, order, t, h, t_eval, out):
    """scipy's BdfDenseOutput at one time."""
    n3 = D.shape[1]
    out[:] = D[0]
    p = 1.0
    for j in range(order):
        p *= (t_eval - (t - h * j)) / (h * (1 + j))
        for i in range(n3):
            out[i] += D[j + 1, i] * p


@njit
def steps(c, D, fs, iv, jac, w, g, lu, ipiv, alpha, gamma, error_const, t_eval, samples, max_steps, y, rec):
    """Take up to ``max_steps`` steps (or until t_bound or a failure), filling
    ``samples[k]`` by dense output for every ``t_eval[k]`` passed; ``y`` receives
    the state after the last accepted step and ``rec[:, j]`` the time, imposed
    strain and mu after the j-th step of this call (``rec`` is (3, >= max_steps), or
    (3, 0) for no record).  Returns the number of steps taken.

    Every exit from the step loop is bounded: a step size that is not a number or
    has fallen below ten spacings of t ends the integration (TOO_SMALL_STEP), as does
    a step that no halving makes acceptable."""
    n3 = D.shape[1]
    y_predict = np.empty(n3)
    scale = np.empty(n3)  # holds 1 / (atol + rtol |x|)
    psi = np.empty(n3)
    x = np.empty(n3)
    d = np.empty(n3)
    f = np.empty(n3)
    dy = np.empty(n3)
    err = np.empty(n3)
    work = np.empty((MAX_ORDER + 1 + 18, max(n3, 6)))
    taken = 0
    while iv[I_STATUS] == RUNNING and taken < max_steps:
        t = fs[F_T]
        t_bound = fs[F_TBOUND]
        rtol, atol = fs[F_RTOL], fs[F_ATOL]
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        order = iv[I_ORDER]
        if fs[F_H] < min_step:
            h_abs = min_step
            change_D(D, order, min_step / fs[F_H], work)
            iv[I_NEQ] = 0
        else:
            h_abs = fs[F_H]
        current_jac = False  # a Jacobian callable: scipy recomputes it on failure
        lu_valid = iv[I_LU] == 1
        accepted = False
        n_iter = 0
        t_new = t
        error_norm = 0.0
        safety = 0.0
        while not accepted:
            if not h_abs >= min_step:  # also for a nan step size
                iv[I_STATUS] = TOO_SMALL_STEP
                return taken
            h = h_abs
            t_new = t + h
            if t_new - t_bound > 0.0:
                t_new = t_bound
                change_D(D, order, abs(t_new - t) / h_abs, work)
                iv[I_NEQ] = 0
                lu_valid = False
            h = t_new - t
            h_abs = abs(h)
            # y_predict = sum_j D[j], psi = sum_j>0 D[j] gamma[j] / alpha[order], the terms
            # added in order of j (row by row, so that each row is one pass over the state)
            for i in range(n3):
                y_predict[i] = 0.0
                psi[i] = 0.0
            for j in range(order + 1):
                for i in range(n3):
                    y_predict[i] += D[j, i]
            for j in range(1, order + 1):
                gj = gamma[j]
                for i in range(n3):
                    psi[i] += D[j, i] * gj
            a = alpha[order]
            for i in range(n3):
                scale[i] = 1.0 / (atol + rtol * abs(y_predict[i]))
                psi[i] /= a
            converged = False
            ch = h / alpha[order]
            while not converged:
                if not lu_valid:
                    iv[I_NLU] += 1
                    kernels.factor(jac, ch, lu, ipiv)
                    lu_valid = True
                # solve_bdf_system: modified Newton iterations
                for i in range(n3):
                    x[i] = y_predict[i]
                    d[i] = 0.0
                dy_norm_old = -1.0
                converged = False
                k = 0
                for k in range(NEWTON_MAXITER):
                    _fun(fs, iv, x, t_new, c, g, f)
                    finite = True
                    for i in range(n3):
                        finite &= math.isfinite(f[i])
                        dy[i] = ch * f[i] - psi[i] - d[i]
                    if not finite:
                        break
                    kernels.solve(jac, lu, ipiv, dy)
                    # the norm of dy, and x, d advanced by dy in the same pass: if the
                    # iteration stops here as diverging, x and d are not used again (the next
                    # attempt starts afresh from y_predict)
                    sq = 0.0
                    for i in range(n3):
                        q = dy[i] * scale[i]
                        sq += q * q
                        x[i] += dy[i]
                        d[i] += dy[i]
                    dy_norm = math.sqrt(sq / n3)
                    if dy_norm_old < 0.0:
                        rate = -1.0
                    else:
                        rate = dy_norm / dy_norm_old
                    tol = fs[F_NEWTON_TOL]
                    if rate >= 0.0 and (
                        rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1.0 - rate) * dy_norm > tol
                    ):
                        break
                    if dy_norm == 0.0 or (rate >= 0.0 and rate / (1.0 - rate) * dy_norm < tol):
                        converged = True
                        break
                    dy_norm_old = dy_norm
                n_iter = k + 1
                if not converged:
                    if current_jac:
                        break
                    _jac(fs, iv, y_predict, t_new, c, w, jac)
                    lu_valid = False
                    current_jac = True
            if not converged:
                factor = 0.5
                h_abs *= factor
                change_D(D, order, factor, work)
                iv[I_NEQ] = 0
                lu_valid = False
                continue
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            for i in range(n3):
                scale[i] = 1.0 / (atol + rtol * abs(x[i]))
            ec = error_const[order]
            sq = 0.0
            for i in range(n3):
                q = ec * d[i] * scale[i]
                sq += q * q
            error_norm = math.sqrt(sq / n3)
            if not error_norm <= 1.0:  # rejected, also for a nan error
                factor = safety * detmath.powr(error_norm, -1.0 / (order + 1))
                factor = factor if factor > MIN_FACTOR else MIN_FACTOR  # MIN_FACTOR for nan
                h_abs *= factor
                change_D(D, order, factor, work)
                iv[I_NEQ] = 0
            else:
                accepted = True
        iv[I_NEQ] += 1
        y[:] = x
        fs[F_TOLD] = t
        fs[F_T] = t_new
        fs[F_H] = h_abs
        iv[I_LU] = 1 if lu_valid else 0
        if rec.shape[1] > taken:
            rec[0, taken] = t_new
            rec[1, taken] = x[n3 - 1]  # imposed strain gamma
            rec[2, taken] = x[n3 - 3]  # mu
        taken += 1
        iv[I_NSTEPS] += 1
        for i in range(n3):
            D[order + 2, i] = d[i] - D[order + 1, i]
            D[order + 1, i] = d[i]
        for j in range(order, -1, -1):
            for i in range(n3):
                D[j, i] += D[j + 1, i]
        if iv[I_NEQ] >= order + 1:
            if order > 1:
                for i in range(n3):
                    err[i] = error_const[order - 1] * D[order, i]
                e_m = _norm(err, scale)
            else:
                e_m = np.inf
            if order < MAX_ORDER:
                for i in range(n3):
                    err[i] = error_const[order + 1] * D[order + 2, i]
                e_p = _norm(err, scale)
            else:
                e_p = np.inf
            f_m = detmath.powr(e_m, -1.0 / order) if e_m > 0.0 else np.inf
            f_0 = detmath.powr(error_norm, -1.0 / (order + 1)) if error_norm > 0.0 else np.inf
            f_p = detmath.powr(e_p, -1.0 / (order + 2)) if e_p > 0.0 else np.inf
            # np.argmax picks the first maximum
            best, delta = f_m, -1
            if f_0 > best:
                best, delta = f_0, 0
            if f_p > best:
                best, delta = f_p, 1
            order += delta
            iv[I_ORDER] = order
            factor = min(MAX_FACTOR, safety * best)
            fs[F_H] *= factor
            change_D(D, order, factor, work)
            iv[I_NEQ] = 0
            iv[I_LU] = 0
        if t_new - t_bound >= 0.0:
            iv[I_STATUS] = FINISHED
        # dense output for the requested times passed by this step
        k_e = iv[I_KEVAL]
        while k_e < t_eval.size and t_eval[k_e] <= t_new:
            _dense(D, iv[I_ORDER], t_new, fs[F_H], t_eval[k_e], samples[k_e])
            k_e += 1
        iv[I_KEVAL] = k_e
        if iv[I_EVAL_STOP] == 1 and k_e >= t_eval.size:
            iv[I_STATUS] = FINISHED  # every requested time passed (the stepper's mode, no t_bound)
    return taken
