"""The engine's own exp, expm1, tanh and log: the same bits on every machine.

The C library chooses the code of its transcendental functions by processor
(glibc has separate FMA and AVX2 versions of exp, pow and others), so their last
bits, and with them a run's results, differ between x86-64 machines.  The
compiled engine therefore computes them here, in plain double arithmetic that
IEEE 754 defines to the bit: additions, multiplications and divisions (each
rounded once, never fused into an FMA: numba, like CPython, emits separate
operations), comparisons, truncation of a double to an integer, and 2^k built
from its bit pattern (:func:`pow2`).  No table, no processor-specific path.

Each function is written once, here, as plain Python: that is the reference.
The same source is compiled by numba when the kernels call it
(:func:`numba.extending.register_jitable`; the one helper with a separate
compiled body is :func:`pow2`, a bit cast).  A test checks the compiled
functions against the plain-Python ones bit for bit, and their accuracy against
80-digit decimal values over the whole range.  The algorithms are those of
fdlibm (Sun's freely distributable libm, the ancestor of most C libraries'
exp), with its constants; every step is written out so that a transcription to
C (plain ``double``, ``-ffp-contract=off``) gives the same bits.

Measured accuracy (``tests/core/test_engine_detmath.py``, against 80-digit
values): exp within 0.77 ulp over [-745.1, 709.7] (subnormal results within 0.69
units of the smallest subnormal), expm1 within 0.73 ulp, tanh within 1.3 ulp (0.78
ulp from |x| = 1 on), log within 0.72 ulp.
"""

from __future__ import annotations

import math
import struct

try:  # the plain-Python reference needs no numba; the compiled engine does
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic, overload, register_jitable
except ImportError:  # pragma: no cover - exercised only without numba
    intrinsic = overload = None

    def register_jitable(fn):  # type: ignore[no-redef]
        return fn

__all__ = ["exp", "expm1", "log", "pow2", "powr", "tanh", "tanh_from_expm1"]

# -- constants (fdlibm's, with their bit patterns where the digits matter) ------------------------------
#: ln 2 split in two: LN2_HI has its last 32 bits zero (0x3fe62e42fee00000), so k * LN2_HI is exact
#: for |k| < 2^11; LN2_LO = ln 2 - LN2_HI to double precision (0x3dea39ef35793c76).
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e00
#: exp(x) overflows above O_THRESHOLD = ln(DBL_MAX) and is below half the smallest subnormal
#: under U_THRESHOLD.
O_THRESHOLD = 7.09782712893383973096e02
U_THRESHOLD = -7.45133219101941108420e02
#: 2^-1000, the second factor of a subnormal result (exactly representable).
TWO_M1000 = 9.33263618503218878990e-302
HALF_LN2 = 0.5 * 0.6931471805599453
THREE_HALVES_LN2 = 1.5 * 0.6931471805599453
# minimax polynomial of R(r^2) = r (exp(r) + 1) / (exp(r) - 1) on [0, 0.347^2] (fdlibm e_exp.c)
P1 = 1.66666666666666019037e-01
P2 = -2.77777777770155933842e-03
P3 = 6.61375632143793436117e-05
P4 = -1.65339022054652515390e-06
P5 = 4.13813679705723846039e-08
# polynomial of expm1's rational form on [-0.347, 0.347] (fdlibm s_expm1.c)
Q1 = -3.33333333333331316428e-02
Q2 = 1.58730158725481460165e-03
Q3 = -7.93650757867487942473e-05
Q4 = 4.00821782732936239552e-06
Q5 = -2.01099218183624371326e-07
# log: polynomial of (log(1+f) - 2s - s R)/... in s^2, s = f / (2 + f) (fdlibm e_log.c)
LG1 = 6.666666666666735130e-01
LG2 = 3.999999999940941908e-01
LG3 = 2.857142874366239149e-01
LG4 = 2.222219843214978396e-01
LG5 = 1.818357216161805012e-01
LG6 = 1.531383769920937332e-01
LG7 = 1.479819860511658591e-01
SQRT_HALF = 0.7071067811865476
#: tanh(x) is 1 in double precision from here on (2 / (exp(2|x|) + 1) is below half a unit of 1
#: from |x| = 19.06 on).
TANH_ONE = 19.1


def pow2(k: int) -> float:
    """2^k for -1022 <= k <= 1023 (a normal double): the double whose biased exponent field
    is k + 1023 and whose mantissa is zero, i.e. the 64-bit integer (k + 1023) << 52 read as a
    double.  In C: ``union { uint64_t i; double d; } u = { (uint64_t)(k + 1023) << 52 }``."""
    return struct.unpack("<d", struct.pack("<q", (k + 1023) << 52))[0]


if overload is not None:

    @intrinsic
    def _double_from_bits(typingctx, bits):
        """The 64-bit integer ``bits`` reinterpreted as a double (no conversion)."""
        if not isinstance(bits, types.Integer):
            return None

        def codegen(context, builder, signature, args):
            v = context.cast(builder, args[0], signature.args[0], types.int64)
            return builder.bitcast(v, ir.DoubleType())

        return types.float64(bits), codegen

    @overload(pow2, inline="always")
    def _pow2_compiled(k):
        """Compiled :func:`pow2`: the same bit pattern, by a bit cast."""

        def impl(k):
            return _double_from_bits((k + 1023) << 52)

        return impl


@register_jitable
def exp(x: float) -> float:
    """e^x (fdlibm's e_exp.c).

    Reduction x = k ln2 + r, |r| <= ln2 / 2, with ln 2 in two parts (k LN2_HI exact);
    exp(r) = 1 + 2r / (R(r^2) - r) with R a minimax polynomial, written so that the
    rounding errors stay below an ulp; then scaled by 2^k, exactly when the result is
    normal, in two factors (one rounding) when it is subnormal."""
    if x != x:
        return x + x  # nan
    if x > O_THRESHOLD:
        return math.inf  # overflow (and +inf)
    if x < U_THRESHOLD:
        return 0.0  # underflow (and -inf)
    ax = abs(x)
    k = 0
    hi = 0.0
    lo = 0.0
    if ax > HALF_LN2:
        if ax < THREE_HALVES_LN2:
            if x > 0.0:
                hi = x - LN2_HI
                lo = LN2_LO
                k = 1
            else:
                hi = x + LN2_HI
                lo = -LN2_LO
                k = -1
        else:
            k = int(INV_LN2 * x + (0.5 if x > 0.0 else -0.5))  # round to nearest, by truncation
            t = float(k)
            hi = x - t * LN2_HI  # exact
            lo = t * LN2_LO
        r = hi - lo
    elif ax < 3.725290298461914e-09:  # |x| < 2^-28: exp(x) = 1 + x to rounding
        return 1.0 + x
    else:
        r = x
    t = r * r
    c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))))
    if k == 0:
        return 1.0 - ((r * c) / (c - 2.0) - r)
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)  # exp(r), in [0.7, 1.42]
    if k >= -1021:
        if k <= 1023:
            return y * pow2(k)  # exact
        return y * pow2(k - 1) * 2.0  # k = 1024 (then y < 1): both products exact
    return y * pow2(k + 1000) * TWO_M1000  # subnormal result: the first product exact, one rounding


@register_jitable
def expm1(x: float) -> float:
    """e^x - 1, accurate also where it is small (fdlibm's s_expm1.c).

    Reduction as in :func:`exp`, keeping the rounding error c of the reduced argument;
    expm1(r) from a rational form in r^2 with a polynomial, then
    expm1(x) = 2^k (expm1(r) + 1) - 1 assembled so that no digits cancel."""
    if x != x:
        return x + x  # nan
    ax = abs(x)
    if ax >= 38.816242111356935:  # |x| >= 56 ln 2
        if x > O_THRESHOLD:
            return math.inf  # overflow (and +inf)
        if x < 0.0:
            return -1.0  # e^x below half an ulp of 1 (and -inf)
    k = 0
    c = 0.0
    if ax > HALF_LN2:
        if ax < THREE_HALVES_LN2:
            if x > 0.0:
                hi = x - LN2_HI
                lo = LN2_LO
                k = 1
            else:
                hi = x + LN2_HI
                lo = -LN2_LO
                k = -1
        else:
            k = int(INV_LN2 * x + (0.5 if x > 0.0 else -0.5))
            t = float(k)
            hi = x - t * LN2_HI  # exact
            lo = t * LN2_LO
        r = hi - lo
        c = (hi - r) - lo  # rounding error of r
    elif ax < 5.551115123125783e-17:  # |x| < 2^-54: expm1(x) = x to rounding
        return x
    else:
        r = x
    hfx = 0.5 * r
    hxs = r * hfx
    r1 = 1.0 + hxs * (Q1 + hxs * (Q2 + hxs * (Q3 + hxs * (Q4 + hxs * Q5))))
    t = 3.0 - r1 * hfx
    e = hxs * ((r1 - t) / (6.0 - r * t))
    if k == 0:
        return r - (r * e - hxs)  # c is 0
    e = r * (e - c) - c
    e -= hxs
    if k == -1:
        return 0.5 * (r - e) - 0.5
    if k == 1:
        if r < -0.25:
            return -2.0 * (e - (r + 0.5))
        return 1.0 + 2.0 * (r - e)
    if k <= -2 or k > 56:  # here exp(x) - 1 = exp(x) to rounding, or -1 + a small exp(x)
        y = 1.0 - (e - r)
        if k <= 1023:
            y = y * pow2(k)  # exact
        else:
            y = y * pow2(k - 1) * 2.0  # k = 1024: y < 1, both products exact
        return y - 1.0
    if k < 20:
        y = (1.0 - pow2(-k)) - (e - r)  # 1 - 2^-k exact for k < 53
        return y * pow2(k)  # exact
    y = r - (e + pow2(-k))
    y += 1.0
    return y * pow2(k)  # exact


@register_jitable
def tanh_from_expm1(t: float) -> float:
    """t / (t + 2) for t = expm1(2|x|), 0 <= t < e^2 - 1: tanh(|x|) below |x| = 1.

    The sum t + 2 is kept exactly as sh + sl (Knuth's two-sum) and the quotient
    q = t / sh corrected once by its residual t - q (sh + sl), with q sh exact by
    Dekker's product (Veltkamp's split by 2^27 + 1): no rounding but the last
    one adds to the error of t, and tanh is within 1.3 ulp below |x| = 1
    (-t / (t + 2) for t = expm1(-2|x|), as fdlibm's tanh, reaches 2 ulp)."""
    sh = t + 2.0
    bb = sh - t
    sl = (t - (sh - bb)) + (2.0 - bb)  # t + 2 = sh + sl exactly
    q = t / sh
    c = 134217729.0 * q
    qh = c - (c - q)
    ql = q - qh
    c = 134217729.0 * sh
    shh = c - (c - sh)
    shl = sh - shh
    p = q * sh
    pe = ((qh * shh - p) + qh * shl + ql * shh) + ql * shl  # q sh = p + pe exactly
    r = ((t - p) - pe) - q * sl  # t - q (sh + sl), to rounding
    return q + r / sh


@register_jitable
def tanh(x: float) -> float:
    """tanh(x): below |x| = 1 from t = expm1(2|x|) as :func:`tanh_from_expm1`, above
    as 1 - 2 / (exp(2|x|) + 1) (within 0.78 ulp there), 1 from |x| = TANH_ONE on;
    the sign of x, signed zeros and nan kept.  ``stz_core.kernels`` computes the
    same in two passes over the cells."""
    a = abs(x)
    if a < 1.0:
        z = tanh_from_expm1(expm1(2.0 * a))
    elif a < TANH_ONE:
        z = 1.0 - 2.0 / (exp(2.0 * a) + 1.0)
    elif a >= TANH_ONE:
        z = 1.0
    else:
        return x  # nan
    return math.copysign(z, x)


@register_jitable
def cosh(x: float) -> float:
    """cosh(x) = (e^|x| + 1/e^|x|) / 2 from :func:`exp` (within 1.1 ulp measured; inf beyond
    |x| = 709.78, where e^|x| overflows, a little before cosh itself does).  Used for the
    initial profile (:func:`stz_core.grid.initial_chi`), whose sech would otherwise be
    numpy's, and numpy's cosh picks its code by processor."""
    e = exp(abs(x))
    return 0.5 * (e + 1.0 / e)


@register_jitable
def log(x: float) -> float:
    """Natural logarithm (fdlibm's e_log.c, with the exponent and mantissa taken apart by
    ``frexp``, which is exact): x = 2^k (1 + f), sqrt(2)/2 <= 1 + f < sqrt(2),
    log(1 + f) = f - (f^2/2 - s (f^2/2 + R(s^2))), s = f / (2 + f)."""
    if x != x:
        return x + x  # nan
    if x <= 0.0:
        return -math.inf if x == 0.0 else math.nan
    if x == math.inf:
        return x
    m, e = math.frexp(x)  # x = m 2^e, 0.5 <= m < 1, exact
    if m < SQRT_HALF:
        m = 2.0 * m  # exact
        e -= 1
    f = m - 1.0  # exact (Sterbenz)
    dk = float(e)
    if f == 0.0:
        return dk * LN2_HI + dk * LN2_LO
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (LG2 + w * (LG4 + w * LG6))
    t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
    R = t2 + t1
    hfsq = 0.5 * f * f
    return dk * LN2_HI - ((hfsq - (s * (hfsq + R) + dk * LN2_LO)) - f)


@register_jitable
def powr(x: float, y: float) -> float:
    """x^y for x > 0 as exp(y log x): not correctly rounded (relative error about
    |y log x| ulp), used only for the integrator's step-size factors, where any value
    within a few ulp serves and only its being the same everywhere matters.
    0 for x = 0 and y > 0, inf for x = 0 and y < 0."""
    if x == 0.0:
        return 0.0 if y > 0.0 else math.inf
    return exp(y * log(x))
