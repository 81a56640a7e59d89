/*
 * floquet.h -- Floquet multipliers of a periodic orbit from the condensed
 * collocation blocks, without ever forming the monodromy matrix.
 *
 * The monodromy matrix is the product M = Phi_N-1 ... Phi_0 of the interval
 * transfer matrices Phi_j = -B_j^-1 A_j (condense.h).  Its eigenvalues can
 * span far more than the double range (exp(1.9*1047) for a slow orbit near
 * a saddle), so M is kept as a QR-orthogonalised sequence: one sweep of
 *   Phi_j Q_j = Q_j+1 R_j
 * gives M Q_0 = Q_N (R_N-1 ... R_0), and repeating the sweep from Q_0 = Q_N
 * is orthogonal iteration on M carried out factor by factor.  The product of
 * the triangular factors is never formed: log-magnitudes come from the sums
 * of log|diag R_j|; a group of multipliers of comparable size (a complex
 * pair, or values within a factor 1e3 that orthogonal iteration separates
 * slowly) is resolved from the product of its diagonal blocks, which is
 * renormalised after each factor.  Every multiplier comes out as
 * (log|mu|, arg mu): log|mu| is always finite, re/im become +-inf only when
 * |mu| overflows.
 */
#ifndef ABK_FLOQUET_H
#define ABK_FLOQUET_H

#include "condense.h"

typedef struct abk_floquet_ws abk_floquet_ws;

abk_floquet_ws *abk_floquet_new(int n, int N);
void abk_floquet_free(abk_floquet_ws *ws);

/* Applies factor j of the product: Y = Phi_j Q (n x n, column-major, ld n).
 * Returns 0 or non-zero on failure. */
typedef int (*abk_factor_fn)(void *ctx, int j, const double *Q, double *Y);

/* Eigenvalues of Phi_N-1 ... Phi_0 (N factors, N <= the ws size).
 * re, im, logabs: n each (unsorted).  Returns 0, or -1 on failure. */
int abk_floquet_product(abk_floquet_ws *ws, int N, abk_factor_fn apply, void *ctx,
                        double *re, double *im, double *logabs);

/* The multipliers of the collocation system S, factored with want_b = 1. */
int abk_floquet_bsys(abk_floquet_ws *ws, const abk_bsys *S, double *re, double *im,
                     double *logabs);

/* AUTO's order: the multiplier nearest +1 first (taken as the trivial one;
 * "nearest" on the exponent: smallest |log mu| = |log|mu| + i arg mu|),
 * the others by increasing distance from the unit circle. */
void abk_floquet_sort(int n, double *re, double *im, double *logabs);

/* NINS = 1 + #(other multipliers with |mu| <= 1 + 1e-5) (sorted input). */
int abk_floquet_nins(int n, const double *logabs);

/* Test functions from sorted multipliers (entry 0 = trivial multiplier):
 *   pd = (-1)^(#real negative multipliers outside the unit circle) * |1 - |mu*||,
 *        mu* the real negative multiplier nearest the unit circle (NAN if none);
 *   tr = the same with the complex pairs (each pair counted once), and
 *        *angle = arg of mu* (Im > 0), the torus angle.
 * Both are continuous through a genuine crossing and change sign there; a
 * change of which multiplier is nearest the circle changes neither sign. */
void abk_floquet_tests(int n, const double *re, const double *im, const double *logabs,
                       double *pd, double *tr, double *angle);

#endif
