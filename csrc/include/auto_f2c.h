/*
 * auto_f2c.h -- the AUTO-style C user interface, as the bundled kernel sees it.
 *
 * A user equations file (func, stpnt, bcnd, icnd, fopt, pvls) written for a
 * stock AUTO-07p compiles unchanged against this header: the same type names,
 * the same six routines, the same `user` table.  This is our own text; only
 * the interface (a published fact) is shared with AUTO-07p.
 *
 * Define ABK_KERNEL_SIDE before including it from kernel sources: that keeps
 * the types and drops the static prototypes and the `user` definition, which
 * belong to the user file alone.
 */
#ifndef ABK_AUTO_F2C_H
#define ABK_AUTO_F2C_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef int integer;
typedef double doublereal;
typedef int logical;
typedef struct { double r, i; } doublecomplex;

#ifndef ABK_KERNEL_SIDE
/* Convenience macros user files written for AUTO expect. */
#ifndef abs
#define abs(x) ((x) >= 0 ? (x) : -(x))
#endif
#ifndef min
#define min(a, b) ((a) <= (b) ? (a) : (b))
#endif
#ifndef max
#define max(a, b) ((a) >= (b) ? (a) : (b))
#endif
#define dmin(a, b) (doublereal) min(a, b)
#define dmax(a, b) (doublereal) max(a, b)
#endif

#define ARRAY2D(array, i, j) array[(i) + (j) * array##_dim1]
#define ARRAY3D(array, i, j, k) array[(i) + ((j) + (k) * array##_dim2) * array##_dim1]

typedef int user_func_t(integer ndim, const doublereal *u, const integer *icp,
                        const doublereal *par, integer ijac, doublereal *f,
                        doublereal *dfdu, doublereal *dfdp);
typedef int user_stpnt_t(integer ndim, doublereal t, doublereal *u, doublereal *par);
typedef int user_bcnd_t(integer ndim, const doublereal *par, const integer *icp,
                        integer nbc, const doublereal *u0, const doublereal *u1,
                        integer ijac, doublereal *f, doublereal *dbc);
typedef int user_icnd_t(integer ndim, const doublereal *par, const integer *icp,
                        integer nint, const doublereal *u, const doublereal *uold,
                        const doublereal *udot, const doublereal *upold, integer ijac,
                        doublereal *fi, doublereal *dint);
typedef int user_fopt_t(integer ndim, const doublereal *u, const integer *icp,
                        const doublereal *par, integer ijac, doublereal *fs,
                        doublereal *dfdu, doublereal *dfdp);
typedef int user_pvls_t(integer ndim, const doublereal *u, doublereal *par);

typedef struct {
    user_func_t *func;
    user_stpnt_t *stpnt;
    user_bcnd_t *bcnd;
    user_icnd_t *icnd;
    user_fopt_t *fopt;
    user_pvls_t *pvls;
    int uses_fortran; /* kept for layout compatibility; always 0 here */
} user_function_list;

/* Solution measures for pvls (NRM, INT, MAX, MIN, BV0, BV1, ...); provided
 * by the kernel for the solution currently being evaluated. */
extern doublereal getp(const char *code, integer ic, const doublereal *u);

#ifndef ABK_KERNEL_SIDE
static int func();
static int stpnt();
static int bcnd();
static int icnd();
static int fopt();
static int pvls();
const user_function_list user = {func, stpnt, bcnd, icnd, fopt, pvls, 0};
#endif

#endif /* ABK_AUTO_F2C_H */
