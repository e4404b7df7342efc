"""Compiled twin of the model (:mod:`stz_core.model` on :mod:`stz_core.rheology`):
the pointwise rheology with its analytic derivatives, the right-hand side, the
Jacobian in bordered-tridiagonal form and the O(N) solve of the Newton systems.

Every formula here is the one of :mod:`stz_core.rheology` (same paper labels),
written for one cell with the chain rule beside it; a test compares both
pointwise over random states, and the analytic Jacobian against the complex
step of the numpy reference.  Requires numba; :mod:`stz_core.engines` falls back
to the scipy engine without it.  exp, expm1 and tanh are those of
:mod:`stz_core.detmath`, never the C library's, so that the results are the
same bits on every x86-64 machine (docs/model.md, "Reproducibility").

Constants travel as one float array ``c`` indexed by the ``C_*`` names.
Jacobian layout, ``jac`` of shape (6, N + 1), for cell i:
``jac[0, i] = J[i, i-1]``, ``jac[1, i] = J[i, i]``, ``jac[2, i] = J[i, i+1]``,
``jac[3, i] = J[i, mu]``, ``jac[4, :] = J[mu, chi_0 .. chi_N-1, mu]``,
``jac[5, :] = J[gamma_pl, chi_0 .. chi_N-1, mu]``.  The columns of gamma_pl and
gamma and the row of gamma are zero.
"""

from __future__ import annotations

import math

import numpy as np

from . import detmath, numba_cache
from .model import Model

njit = numba_cache.njit

# indices into the constants array
C_EPS0, C_EPSZ, C_A, C_B, C_CHIHAT, C_CHITILDE, C_R0, C_A0, C_EPS1 = range(9)
C_XI0, C_TAUFR, C_RHOFLOOR, C_TAU, C_QLOCAL, C_GP, C_D0A2, C_FORM, C_DY = range(9, 18)
N_CONST = 18
FORMS = {"none": 0.0, "linear": 1.0, "quadratic": 2.0}


def constants_array(model: Model) -> np.ndarray:
    """The model's constants packed for the kernels."""
    k = model.constants
    c = np.zeros(N_CONST)
    c[C_EPS0], c[C_EPSZ], c[C_A], c[C_B] = k.eps0, k.eps_z, k.A, k.B
    c[C_CHIHAT], c[C_CHITILDE], c[C_R0], c[C_A0], c[C_EPS1] = k.chi_hat, k.chi_tilde, k.R0, k.A0, k.eps1
    c[C_XI0], c[C_TAUFR], c[C_RHOFLOOR], c[C_TAU] = k.xi0, k.tau_fr, k.rho_floor, model.tau
    c[C_QLOCAL] = 1.0 if k.q_source == "local" else 0.0
    c[C_GP] = model.G_over_p
    c[C_D0A2] = model.D0a2 if model.diffusion_form != "none" else 0.0
    c[C_FORM] = FORMS[model.diffusion_form]
    c[C_DY] = model.grid.dy
    return c


@njit(inline="always")
def tanh(u: float) -> float:
    """tanh, by its series u - u^3/3 where that is exact to rounding (|u| < 1e-5: the
    next term is below 2e-21 u), which spares the library call in cells far below yield."""
    if abs(u) < 1e-5:
        return u * (1.0 - u * u / 3.0)
    return detmath.tanh(u)


@njit(inline="always")
def exp_neg(a: float) -> float:
    """exp(-a) for a >= 0, by its series where that is exact to rounding (a < 1e-5: the
    next term is below 5e-22), which spares the library call in cells with little flow."""
    if a < 1e-5:
        return 1.0 - a * (1.0 - a * (0.5 - a / 6.0))
    return detmath.exp(-a)


@njit(inline="always")
def _point_z(chi: float, mu: float, c: np.ndarray) -> float:
    """The argument of T of :func:`point`."""
    return c[C_EPS0] * mu / (c[C_EPSZ] * chi)


@njit
def point(chi: float, mu: float, strain_rate: float, rho: float, c: np.ndarray):
    """(gdot_pl, local dchi/dt) of one cell and their derivatives in chi and mu.

    Returns (g, s, g_chi, g_mu, s_chi, s_mu); eqs. as in rheology.local_rates.
    """
    return _point(chi, mu, strain_rate, rho, c, detmath.tanh(_point_z(chi, mu, c)), detmath.exp(-1.0 / chi))


@njit(inline="always")
def _point(chi: float, mu: float, strain_rate: float, rho: float, c: np.ndarray, T: float, E: float):
    """:func:`point` given T = tanh(z) and E = exp(-1/chi) of the cell."""
    eps0, tau, R0 = c[C_EPS0], c[C_TAU], c[C_R0]
    # T = tanh(eps0 mu / (eps_Z chi))                      (after simplified_meq)
    z = _point_z(chi, mu, c)
    dT_dz = 1.0 - T * T
    T_chi = -dT_dz * z / chi
    T_mu = dT_dz * eps0 / (c[C_EPSZ] * chi)
    # mu0 = A - B chi below chi0 = chi_hat, constant above (s0)
    if chi < c[C_CHIHAT]:
        mu0 = c[C_A] - c[C_B] * chi
        mu0_chi = -c[C_B]
    else:
        mu0 = c[C_A] - c[C_B] * c[C_CHIHAT]
        mu0_chi = 0.0
    # m_eq, smaller root of (mu/mu0) m^2 - b m + T = 0, rho floored inside (meq)
    k = mu / mu0
    k_chi = -mu * mu0_chi / (mu0 * mu0)
    k_mu = 1.0 / mu0
    kT = k * T
    kT_chi = k_chi * T + k * T_chi
    kT_mu = k_mu * T + k * T_mu
    r = max(rho, c[C_RHOFLOOR]) / (2.0 * R0)
    disc = (1.0 - kT) ** 2 + r * (2.0 * (1.0 + kT) + r)
    ddisc_dkT = 2.0 * (kT - 1.0 + r)
    b = 1.0 + kT + r
    sq = math.sqrt(disc)
    dsq_dkT = 0.5 * ddisc_dkT / sq if sq > 0.0 else 0.0
    den = b + sq
    m = 2.0 * T / den
    dden_dkT = 1.0 + dsq_dkT
    m_chi = 2.0 * T_chi / den - m * dden_dkT * kT_chi / den
    m_mu = 2.0 * T_mu / den - m * dden_dkT * kT_mu / den
    # gdot_pl = 2 eps0 Lambda R0 (T - m) / tau, Lambda = 2 exp(-1/chi) (gammadot, lambda_eq)
    E_chi = E / (chi * chi)
    Tm = T - m
    Tm_chi = T_chi - m_chi
    Tm_mu = T_mu - m_mu
    a = 4.0 * eps0 * R0 / tau
    g = a * E * Tm
    g_chi = a * (E_chi * Tm + E * Tm_chi)
    g_mu = a * E * Tm_mu
    # Gamma = 2 (mu/mu0) R0 (T - m) (mechnoise)
    Gam = 2.0 * R0 * k * Tm
    Gam_chi = 2.0 * R0 * (k_chi * Tm + k * Tm_chi)
    Gam_mu = 2.0 * R0 * (k_mu * Tm + k * Tm_mu)
    # xi = xi0 tanh((tau_fr gdot_pl)^2) (before chidot_final)
    u = (c[C_TAUFR] * g) ** 2
    th = tanh(u)
    dxi_dg = c[C_XI0] * (1.0 - th * th) * 2.0 * c[C_TAUFR] ** 2 * g
    xi = c[C_XI0] * th
    xi_chi = dxi_dg * g_chi
    xi_mu = dxi_dg * g_mu
    # chidot, local part: shear dilation, frictional compaction and vibration
    ch = c[C_CHIHAT]
    P = 2.0 * eps0 * mu0 * E / c[C_EPS1]
    P_chi = 2.0 * eps0 * (mu0_chi * E + mu0 * E_chi) / c[C_EPS1]
    Q = Gam * (1.0 - chi / ch) - xi * chi / ch
    Q_chi = Gam_chi * (1.0 - chi / ch) - Gam / ch - xi_chi * chi / ch - xi / ch
    Q_mu = Gam_mu * (1.0 - chi / ch) - xi_mu * chi / ch
    src = P * Q
    src_chi = P_chi * Q + P * Q_chi
    src_mu = P * Q_mu
    if rho > 0.0:
        # r(q, rho) = exp(-q^2 / rho), q = tau gdot_pl (local) or tau gdot (imposed) (after sschi)
        if c[C_QLOCAL] > 0.0:
            q = tau * g
            q_chi = tau * g_chi
            q_mu = tau * g_mu
        else:
            q = tau * strain_rate
            q_chi = 0.0
            q_mu = 0.0
        vf = exp_neg((q * q) / rho)
        vf_q = -2.0 * q * vf / rho
        av = c[C_A0] * rho / c[C_EPS1]
        ct = c[C_CHITILDE]
        src += av * (1.0 - vf * chi / ct)
        src_chi -= av * (vf_q * q_chi * chi + vf) / ct
        src_mu -= av * vf_q * q_mu * chi / ct
    return g, src / tau, g_chi, g_mu, src_chi / tau, src_mu / tau


@njit
def derived(c: np.ndarray, strain_rate: float, rho: float):
    """The per-call constants of :func:`local_rates` (divisions by constants done once;
    rho itself at [16], see the vibration part there)."""
    tau, R0 = c[C_TAU], c[C_R0]
    vib = rho > 0.0
    return (
        c[C_EPS0] / c[C_EPSZ], c[C_A], c[C_B], c[C_CHIHAT], c[C_A] - c[C_B] * c[C_CHIHAT],
        max(rho, c[C_RHOFLOOR]) / (2.0 * R0), 4.0 * c[C_EPS0] * R0 / tau, 2.0 * R0, 1.0 / c[C_CHIHAT],
        c[C_XI0], c[C_TAUFR], 2.0 * c[C_EPS0] / (c[C_EPS1] * tau),
        c[C_A0] * rho / (c[C_EPS1] * tau) if vib else 0.0, c[C_QLOCAL] > 0.0, tau * strain_rate, tau,
        rho, 1.0 / c[C_CHITILDE],
    )


#: From here on tanh is 1 in double precision (:data:`stz_core.detmath.TANH_ONE`).
TANH_ONE = detmath.TANH_ONE


@njit(inline="always")
def _tanh_lib(x: float) -> float:
    """The call from which :func:`_tanh_end` makes tanh(x), as :func:`stz_core.detmath.tanh`
    computes it: expm1(2|x|) below |x| = 1, exp(2|x|) from there on; none from |x| =
    TANH_ONE on (or for nan), where the result does not depend on it."""
    a = abs(x)
    if a < 1.0:
        return detmath.expm1(2.0 * a)
    if a < TANH_ONE:
        return detmath.exp(2.0 * a)
    return 0.0


@njit(inline="always")
def _tanh_end(x: float, t: float) -> float:
    """tanh(x) from t = _tanh_lib(x), cut from the exp or expm1 so that those of all cells
    run back to back and these divisions vectorise; the same bits as
    :func:`stz_core.detmath.tanh` (tested)."""
    a = abs(x)
    if a < 1.0:
        z = detmath.tanh_from_expm1(t)
    elif a < TANH_ONE:
        z = 1.0 - 2.0 / (t + 1.0)
    elif a >= TANH_ONE:
        z = 1.0
    else:
        return x  # nan
    return math.copysign(z, x)


@njit
def local_rates(x: np.ndarray, d, g: np.ndarray, src: np.ndarray, w: np.ndarray, chidot: bool = True) -> None:
    """gdot_pl into ``g`` and the local dchi/dt into ``src[:N]`` of every cell of the state
    ``x``, without derivatives (the RHS path): the formulas of :func:`point` with the
    constants of :func:`derived`; ``w`` is (3, N) scratch.  Without ``chidot`` only ``g``
    is meant (``src`` is left partly done), for outputs.

    The cells are taken in passes, each one operation of the formulas over all cells, so
    that the library calls (exp, and exp or expm1 for tanh) of neighbouring cells overlap
    instead of waiting for each other down one cell's chain, and the arithmetic between
    them vectorises.
    """
    n = g.size
    mu = x[n]
    E, z, t = w[0], w[1], w[2]
    for i in range(n):
        a = 1.0 / x[i]
        E[i] = a
        z[i] = d[0] * mu * a  # argument of T (after simplified_meq)
    for i in range(n):
        E[i] = detmath.exp(-E[i])  # exp(-1/chi) of Lambda (lambda_eq)
        t[i] = _tanh_lib(z[i])
    for i in range(n):
        chi = x[i]
        T = _tanh_end(z[i], t[i])  # T = tanh(eps0 mu / (eps_Z chi)) (after simplified_meq)
        mu0 = d[1] - d[2] * chi if chi < d[3] else d[4]  # s0
        k = mu / mu0
        kT = k * T
        r = d[5]
        m = 2.0 * T / (1.0 + kT + r + math.sqrt((1.0 - kT) ** 2 + r * (2.0 * (1.0 + kT) + r)))  # meq
        Tm = T - m
        Ei = E[i]
        g[i] = d[6] * Ei * Tm  # gammadot
        src[i] = d[7] * k * Tm * (1.0 - chi * d[8])  # Gamma (mechnoise) (1 - chi/chi_hat)
        E[i] = d[11] * mu0 * Ei  # prefactor of the shear part of chidot, per second
    if not chidot:
        return
    if d[9] > 0.0:
        # xi = xi0 tanh((tau_fr gdot_pl)^2) (before chidot_final); tanh by its series
        # u (1 - u^2/3) where that is exact to rounding (u < 1e-5, see :func:`tanh`)
        for i in range(n):
            u = (d[10] * g[i]) ** 2
            z[i] = u
            if u >= 1e-5:
                t[i] = _tanh_lib(u)
        for i in range(n):
            u = z[i]
            th = u * (1.0 - u * u / 3.0) if u < 1e-5 else _tanh_end(u, t[i])
            src[i] = E[i] * (src[i] - d[9] * th * x[i] * d[8])  # xi chi / chi_hat; chidot, shear part
    else:
        for i in range(n):
            src[i] = E[i] * src[i]  # chidot, shear part, per second
    if d[12] > 0.0:
        for i in range(n):
            q = d[15] * g[i] if d[13] else d[14]
            # q^2 / rho by a division, not times a reciprocal: 1 / rho overflows to inf for a
            # subnormal rho (< 2^-1024), and 0 * inf is nan in every cell with q = 0
            src[i] += d[12] * (1.0 - exp_neg((q * q) / d[16]) * x[i] * d[17])  # vibration part


@njit
def face_d(g: float, c: np.ndarray):
    """Face diffusivity D(g) and dD/dg (grid.face_diffusivity)."""
    form = c[C_FORM]
    if form == 1.0:
        if g < 0.0:
            return -c[C_D0A2] * g, -c[C_D0A2]
        return c[C_D0A2] * g, c[C_D0A2]
    if form == 2.0:
        return c[C_D0A2] * c[C_TAU] * g * g, 2.0 * c[C_D0A2] * c[C_TAU] * g
    return 0.0, 0.0


@njit
def rhs(x: np.ndarray, strain_rate: float, rho: float, c: np.ndarray, g: np.ndarray, out: np.ndarray):
    """dx/dt into ``out``; ``g`` receives the cell plastic rates (model.rhs)."""
    n = g.size
    w = np.empty((3, n))
    local_rates(x, derived(c, strain_rate, rho), g, out, w)
    total = 0.0
    if c[C_D0A2] > 0.0 and n > 1:
        inv_dy2 = 1.0 / (c[C_DY] * c[C_DY])
        flux = w[0]
        for f in range(n - 1):
            D, _ = face_d(0.5 * (g[f] + g[f + 1]), c)
            flux[f] = D * (x[f + 1] - x[f]) * inv_dy2
            total += g[f]
        total += g[n - 1]
        # flux f enters cell f with +, cell f + 1 with - (each cell: the face below first)
        out[0] += flux[0]
        for i in range(1, n - 1):
            out[i] = out[i] - flux[i - 1] + flux[i]
        out[n - 1] -= flux[n - 2]
    else:
        for i in range(n):
            total += g[i]
    mean = total / n
    out[n] = c[C_GP] * (strain_rate - mean)  # eq. sdot / p
    out[n + 1] = mean
    out[n + 2] = strain_rate


@njit
def jacobian(x: np.ndarray, strain_rate: float, rho: float, c: np.ndarray, w: np.ndarray, jac: np.ndarray):
    """Analytic Jacobian into ``jac`` (layout in the module doc); ``w`` is (4, N) scratch."""
    n = w.shape[1]
    mu = x[n]
    jac[:, :] = 0.0
    g_mu_tot = 0.0
    # T and exp(-1/chi) of all cells first, so that these calls run back to back
    for i in range(n):
        w[1, i] = detmath.tanh(_point_z(x[i], mu, c))
        w[2, i] = detmath.exp(-1.0 / x[i])
    for i in range(n):
        gi, _, g_chi, g_mu, s_chi, s_mu = _point(x[i], mu, strain_rate, rho, c, w[1, i], w[2, i])
        w[0, i] = gi
        w[1, i] = g_chi
        w[2, i] = g_mu
        jac[1, i] = s_chi
        jac[3, i] = s_mu
        jac[4, i] = -c[C_GP] * g_chi / n
        jac[5, i] = g_chi / n
        g_mu_tot += g_mu
    if c[C_D0A2] > 0.0:
        dy2 = c[C_DY] * c[C_DY]
        for f in range(n - 1):
            D, dD = face_d(0.5 * (w[0, f] + w[0, f + 1]), c)
            diff = (x[f + 1] - x[f]) / dy2
            # flux_f = D (chi_{f+1} - chi_f) / dy^2 enters row f with +, row f+1 with -
            fl_l = 0.5 * dD * w[1, f] * diff - D / dy2
            fl_r = 0.5 * dD * w[1, f + 1] * diff + D / dy2
            fl_m = 0.5 * dD * (w[2, f] + w[2, f + 1]) * diff
            jac[1, f] += fl_l
            jac[2, f] += fl_r
            jac[3, f] += fl_m
            jac[0, f + 1] -= fl_l
            jac[1, f + 1] -= fl_r
            jac[3, f + 1] -= fl_m
    jac[4, n] = -c[C_GP] * g_mu_tot / n
    jac[5, n] = g_mu_tot / n


@njit
def factor(jac: np.ndarray, ch: float, lu: np.ndarray, ipiv: np.ndarray) -> bool:
    """Factor M = I - ch J (chi and mu rows) into ``lu`` (7, N+1); False if singular.

    The tridiagonal block T is factored with partial pivoting (as LAPACK gttrf),
    then z = T^-1 u for the border column u and the Schur complement
    s = w - v.z, so each solve is two tridiagonal sweeps and a dot product.
    lu rows: 0 dl, 1 1/d, 2 du, 3 du2, 4 z, 5 v (and ch in lu[5, N]), 6 s at [6, 0] and
    at [6, 1] 1 if rows were interchanged, else 0.
    """
    n = ipiv.size
    dl, d, du, du2 = lu[0], lu[1], lu[2], lu[3]
    lu[6, 1] = 0.0
    for i in range(n):
        d[i] = 1.0 - ch * jac[1, i]
        du2[i] = 0.0
    for i in range(n - 1):
        dl[i] = -ch * jac[0, i + 1]
        du[i] = -ch * jac[2, i]
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):
            ipiv[i] = i
            if d[i] != 0.0:
                fact = dl[i] / d[i]
                dl[i] = fact
                d[i + 1] -= fact * du[i]
        else:
            fact = d[i] / dl[i]
            d[i] = dl[i]
            dl[i] = fact
            temp = du[i]
            du[i] = d[i + 1]
            d[i + 1] = temp - fact * d[i + 1]
            if i < n - 2:
                du2[i] = du[i + 1]
                du[i + 1] = -fact * du[i + 1]
            ipiv[i] = i + 1
            lu[6, 1] = 1.0
    ipiv[n - 1] = n - 1
    for i in range(n):
        if d[i] == 0.0:
            return False
        d[i] = 1.0 / d[i]  # kept as reciprocals: the solves multiply
    z = lu[4]
    for i in range(n):
        z[i] = -ch * jac[3, i]
    _tri_solve(lu, ipiv, z)
    s = 1.0 - ch * jac[4, n]
    for i in range(n):
        lu[5, i] = -ch * jac[4, i]
        s -= lu[5, i] * z[i]
    lu[5, n] = ch
    lu[6, 0] = s
    return s != 0.0


@njit
def _tri_solve(lu: np.ndarray, ipiv: np.ndarray, b: np.ndarray) -> None:
    """Solve T b_new = b in place with the factors of :func:`factor` (LAPACK gttrs).

    The entry each sweep carries to the next row is kept in a register rather than
    read back from ``b``; without row interchanges (``lu[6, 1] == 0``, the usual case)
    du2 is zero and its term is left out.  Same arithmetic as gttrs, to the last bit."""
    n = ipiv.size
    dl, d, du, du2 = lu[0], lu[1], lu[2], lu[3]
    cur = b[0]
    for i in range(n - 1):
        if ipiv[i] == i:
            nxt = b[i + 1] - dl[i] * cur
            b[i] = cur
        else:
            nxt = cur - dl[i] * b[i + 1]
            b[i] = b[i + 1]
        cur = nxt
    b2 = cur * d[n - 1]
    b[n - 1] = b2
    if n < 2:
        return
    b1 = (b[n - 2] - du[n - 2] * b2) * d[n - 2]
    b[n - 2] = b1
    if lu[6, 1] == 0.0:
        for i in range(n - 3, -1, -1):
            b1 = (b[i] - du[i] * b1) * d[i]
            b[i] = b1
    else:
        for i in range(n - 3, -1, -1):
            b0 = (b[i] - du[i] * b1 - du2[i] * b2) * d[i]
            b[i] = b0
            b2 = b1
            b1 = b0


@njit
def solve(jac: np.ndarray, lu: np.ndarray, ipiv: np.ndarray, b: np.ndarray) -> None:
    """Solve (I - ch J) x = b in place for the whole state vector (N + 3)."""
    n = ipiv.size
    _tri_solve(lu, ipiv, b)  # b[:n] <- T^-1 b[:n] (only the first n entries are touched)
    vz = 0.0
    for i in range(n):
        vz += lu[5, i] * b[i]
    m = (b[n] - vz) / lu[6, 0]
    for i in range(n):
        b[i] -= lu[4, i] * m
    b[n] = m
    ch = lu[5, n]
    acc = jac[5, n] * m
    for i in range(n):
        acc += jac[5, i] * b[i]
    b[n + 1] += ch * acc
    # row of gamma is the identity: b[n + 2] unchanged


def dense_jacobian(jac: np.ndarray, n: int) -> np.ndarray:
    """The full (N + 3)^2 matrix of a kernel Jacobian (for tests and inspection)."""
    J = np.zeros((n + 3, n + 3))
    for i in range(n):
        if i > 0:
            J[i, i - 1] = jac[0, i]
        J[i, i] = jac[1, i]
        if i < n - 1:
            J[i, i + 1] = jac[2, i]
        J[i, n] = jac[3, i]
    J[n, : n + 1] = jac[4]
    J[n + 1, : n + 1] = jac[5]
    return J


@njit
def localization_fraction(y: np.ndarray, g: np.ndarray, window: float, thickness: float) -> float:
    """Compiled twin of :func:`stz_core.diagnostics.localization_fraction` (|g| taken inside)."""
    n = g.size
    dy = thickness / n
    total = 0.0
    imax = 0
    gmax = -1.0
    for i in range(n):
        a = abs(g[i])
        total += a
        if a > gmax:
            gmax = a
            imax = i
    total *= dy
    if not math.isfinite(total) or total <= 0.0:
        return window
    w = window * thickness
    lo = min(max(y[imax] - 0.5 * w, -0.5 * thickness), 0.5 * thickness - w)
    hi = lo + w
    inside = 0.0
    for i in range(n):
        ov = min(y[i] + 0.5 * dy, hi) - max(y[i] - 0.5 * dy, lo)
        if ov > 0.0:
            inside += abs(g[i]) * ov
    return min(1.0, inside / total)


@njit
def band_width(y: np.ndarray, g: np.ndarray) -> float:
    """Compiled twin of :func:`stz_core.diagnostics.band_width` (|g| taken inside)."""
    n = g.size
    dy = y[1] - y[0] if n > 1 else 1.0
    i = 0
    gmax = -1.0
    for j in range(n):
        if abs(g[j]) > gmax:
            gmax = abs(g[j])
            i = j
    half = 0.5 * gmax
    if not math.isfinite(half) or half <= 0.0:
        return n * dy
    j = i
    while j > 0 and abs(g[j - 1]) >= half:
        j -= 1
    if j == 0:
        left = y[0] - 0.5 * dy
    else:
        left = y[j - 1] + dy * (half - abs(g[j - 1])) / (abs(g[j]) - abs(g[j - 1]))
    k = i
    while k < n - 1 and abs(g[k + 1]) >= half:
        k += 1
    if k == n - 1:
        right = y[n - 1] + 0.5 * dy
    else:
        right = y[k] + dy * (abs(g[k]) - half) / (abs(g[k]) - abs(g[k + 1]))
    return right - left


@njit
def outputs(xs: np.ndarray, strain_rate: np.ndarray, rho: np.ndarray, c: np.ndarray, y: np.ndarray,
            window: float, thickness: float, gpl: np.ndarray, loc: np.ndarray, bw: np.ndarray) -> None:
    """Plastic rates (K, N), localization fraction and band width (K) of K states."""
    n = y.size
    src = np.empty(n)
    w = np.empty((3, n))
    for k in range(xs.shape[0]):
        local_rates(xs[k], derived(c, strain_rate[k], rho[k]), gpl[k], src, w, False)
        loc[k] = localization_fraction(y, gpl[k], window, thickness)
        bw[k] = band_width(y, gpl[k])


@njit
def layer_outputs(x: np.ndarray, strain_rate: float, rho: float, c: np.ndarray, y: np.ndarray, window: float,
                  thickness: float, gpl: np.ndarray, w: np.ndarray):
    """The outputs of one state (GougeLayer.outputs): plastic rates into ``gpl`` and
    (localization fraction, band width, chi max, chi mean, mean plastic rate); ``w`` is
    (4, N) scratch (its last row for the unused chidot part)."""
    n = y.size
    local_rates(x, derived(c, strain_rate, rho), gpl, w[3], w[:3], False)
    cmax = x[0]
    csum = 0.0
    gsum = 0.0
    for i in range(n):
        cmax = max(cmax, x[i])
        csum += x[i]
        gsum += gpl[i]
    return (localization_fraction(y, gpl, window, thickness), band_width(y, gpl), cmax, csum / n, gsum / n)
