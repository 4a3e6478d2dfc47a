"""exp and log for compiled loops: plain arithmetic that LLVM can vectorise, within 1 ulp.

A call to the C library's ``exp`` or ``log`` is opaque to LLVM, so a loop that makes one
stays scalar: numba has no vector maths library here. These two are written in additions,
multiplications, one division and bit operations on the IEEE 754 representation, so a loop
over buildings that calls them compiles to AVX2 instructions four lanes at a time. The same
code gives the same numbers on every machine, whatever its C library.

Both follow the classic reduction of Sun's fdlibm (``e_exp.c`` and ``e_log.c``):

- exp(x) = 2^k exp(r), k = round(x / ln 2), r = x - k ln 2 with ln 2 in two parts, and
  exp(r) = 1 + 2r / (2 - R(r)) from fdlibm's minimax polynomial in r^2;
- log(x) = k ln 2 + log(1 + f), x = 2^k (1 + f) with 1 + f in [sqrt(2)/2, sqrt(2)), and
  log(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2)), s = f / (2 + f), from fdlibm's polynomial.

Both are within 1 ulp of the correctly rounded result for every finite input (the tests
measure it against numpy over the whole range), and about one result in ten differs from
the C library's in its last bit. Special values follow IEEE 754: exp(+inf) = inf,
exp(-inf) = 0, exp overflows to inf above 709.78 and underflows through the subnormals to 0;
log(0) = -inf, log(x < 0) = nan, log(inf) = inf; nan gives nan.
"""

from __future__ import annotations

import math

import numba
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def bits_of(typingctx, value):
    """The IEEE 754 bits of a float64, as an int64 (compiled code only)."""
    if value != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def float_of(typingctx, bits):
    """The float64 whose IEEE 754 bits are the int64 ``bits`` (compiled code only)."""
    if bits != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


# ln 2 in two parts: LN2_HI has its low 32 bits zero, so k LN2_HI is exact for |k| < 2^20.
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e00
#: 1.5 * 2^52: adding it rounds a float of magnitude below 2^51 to an integer, in the low bits.
ROUNDING_SHIFT = 6755399441055744.0
#: exp's argument is clamped to this range first: beyond it the result is 0 or inf anyway.
EXP_LOWEST, EXP_HIGHEST = -746.0, 710.0
# fdlibm's minimax coefficients of R(r) = r - (exp(r) - 1) (2 - ...) for |r| <= ln 2 / 2.
EXP_P1 = 1.66666666666666019037e-01
EXP_P2 = -2.77777777770155933842e-03
EXP_P3 = 6.61375632143793436117e-05
EXP_P4 = -1.65339022054652515390e-06
EXP_P5 = 4.13813679705723846039e-08
# fdlibm's coefficients of log(1 + f) = 2s + s R(s^2), |s| <= 0.1716 (about 2/3, 2/5, ...).
LOG_LG1 = 6.666666666666735130e-01
LOG_LG2 = 3.999999999940941908e-01
LOG_LG3 = 2.857142874366239149e-01
LOG_LG4 = 2.222219843214978396e-01
LOG_LG5 = 1.818357216161805012e-01
LOG_LG6 = 1.531383769920937332e-01
LOG_LG7 = 1.479819860511658591e-01
SQRT2 = 1.4142135623730951
SMALLEST_NORMAL = 2.2250738585072014e-308
TWO_TO_54 = 18014398509481984.0
MANTISSA_BITS = 0x000FFFFFFFFFFFFF
ONE_BITS = 0x3FF0000000000000  # the bits of 1.0: exponent 1023, mantissa 0


@numba.njit(cache=True, inline="always")
def power_of_two(k):
    """2^k for an integer k in [-1022, 1023], built from its exponent bits."""
    return float_of((k + 1023) << 52)


@numba.njit(cache=True, inline="always")
def exp(x: float) -> float:
    """e^x within 1 ulp; vectorisable (see the module's docstring)."""
    clamped = min(max(x, EXP_LOWEST), EXP_HIGHEST)
    shifted = clamped * INV_LN2 + ROUNDING_SHIFT
    k_float = shifted - ROUNDING_SHIFT  # round(x / ln 2)
    k = bits_of(shifted) - bits_of(ROUNDING_SHIFT)  # the same integer, from the low bits
    high = clamped - k_float * LN2_HI
    low = k_float * LN2_LO
    r = high - low
    r2 = r * r
    c = r - r2 * (EXP_P1 + r2 * (EXP_P2 + r2 * (EXP_P3 + r2 * (EXP_P4 + r2 * EXP_P5))))
    exp_r = 1.0 - ((low - (r * c) / (2.0 - c)) - high)
    # 2^k in two factors: k runs from -1076 to 1024 here, past the exponent's range.
    half = k >> 1
    result = exp_r * power_of_two(half) * power_of_two(k - half)
    return x if x != x else result


@numba.njit(cache=True, inline="always")
def log(x: float) -> float:
    """The natural logarithm within 1 ulp; vectorisable (see the module's docstring)."""
    subnormal = x < SMALLEST_NORMAL
    bits = bits_of(x * TWO_TO_54 if subnormal else x)
    k = ((bits >> 52) & 0x7FF) - 1023 - (54 if subnormal else 0)
    mantissa = float_of((bits & MANTISSA_BITS) | ONE_BITS)  # in [1, 2)
    above = mantissa > SQRT2
    mantissa = mantissa * 0.5 if above else mantissa
    k = k + 1 if above else k
    f = mantissa - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    odd = w * (LOG_LG2 + w * (LOG_LG4 + w * LOG_LG6))
    even = z * (LOG_LG1 + w * (LOG_LG3 + w * (LOG_LG5 + w * LOG_LG7)))
    half_f2 = 0.5 * f * f
    k_float = float(k)
    result = k_float * LN2_HI - ((half_f2 - (s * (half_f2 + (even + odd)) + k_float * LN2_LO)) - f)
    if x == 0.0:
        result = -math.inf
    if x < 0.0 or x != x:
        result = math.nan
    if x == math.inf:
        result = math.inf
    return result
