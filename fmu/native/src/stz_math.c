/* exp, expm1 and tanh of the native layer: the C library's, as the compiled
 * engine takes them (stz_core/libm.py binds the library's exp; numba's
 * math.expm1 and math.tanh call the library's).  See stz_math.h. */
#include <math.h>

#include "stz_math.h"

double stz_exp(double x) { return exp(x); }

double stz_expm1(double x) { return expm1(x); }

double stz_tanh(double x) { return tanh(x); }
