/* The elementary functions of the layer's arithmetic, in one place.
 *
 * Every exp, expm1 and tanh of the native layer goes through these three, so
 * that the arithmetic a run depends on can be replaced in one file (they are
 * the ones the compiled engine, stz_core/kernels.py, takes from its library:
 * libm.exp, math.expm1 and math.tanh).  stz_math.c defines them.
 */
#ifndef STZ_MATH_H
#define STZ_MATH_H

double stz_exp(double x);
double stz_expm1(double x);
double stz_tanh(double x);

#endif
