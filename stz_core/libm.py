"""The C library's exp, called directly from compiled code.

numba's ``math.exp`` reaches the C library through a bridge function of numba's own,
and on Linux the bridge is linked to glibc's oldest ``exp`` entry point, kept for
binary compatibility, which wraps the computation in errno handling; on the compiled
right-hand side these two layers cost about a fifth of the time of each exp.
:func:`exp` calls the library's current ``exp`` through a symbol of this package,
bound to it when this module is imported: the same computation, the same result to
the last bit (tested).  Where the current entry point cannot be looked up, the symbol
is bound to numba's bridge, so that the compiled (and cached) code is the same
everywhere and only the binding differs.
"""

from __future__ import annotations

import ctypes

import llvmlite.binding as ll
from llvmlite import ir
from numba import _helperlib, types
from numba.core import cgutils
from numba.extending import intrinsic

#: Name of the symbol the compiled code calls (bound once per process).
SYMBOL = "stz_gouge_libm_exp"


def _exp_address() -> tuple[int, str]:
    """Address of the C library's current exp and where it came from."""
    try:
        fn = ctypes.CDLL(None).exp  # the process's own C library (CPython links it)
        return int(ctypes.cast(fn, ctypes.c_void_p).value), "C library"
    except (OSError, AttributeError, TypeError, ValueError):
        return int(_helperlib.c_helpers["exp"]), "numba"


ADDRESS, SOURCE = _exp_address()
ll.add_symbol(SYMBOL, ADDRESS)


@intrinsic
def exp(typingctx, x):
    """exp(x) of a float64, by the C library's exp."""
    if not isinstance(x, types.Float):
        return None
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, SYMBOL)
        arg = context.cast(builder, args[0], signature.args[0], types.float64)
        return builder.call(fn, [arg])

    return sig, codegen
