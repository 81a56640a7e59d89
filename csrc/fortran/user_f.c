/*
 * user_f.c -- the `user` routine table of a Fortran user file.
 *
 * AUTO's Fortran interface passes every argument by reference, arrays as
 * DOUBLE PRECISION with 1-based indices (the memory layout of the C
 * interface: DFDU(NDIM,NDIM) and DFDP(NDIM,*) are column-major), and puts
 * some arguments in another order than the C routines:
 *   FUNC (NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
 *   STPNT(NDIM,U,PAR,T)
 *   BCND (NDIM,PAR,ICP,NBC,U0,U1,FB,IJAC,DBC)
 *   ICND (NDIM,PAR,ICP,NINT,U,UOLD,UDOT,UPOLD,FI,IJAC,DINT)
 *   FOPT (NDIM,U,ICP,PAR,IJAC,FS,DFDU,DFDP)
 *   PVLS (NDIM,U,PAR)
 * gfortran names them func_, stpnt_, ...  These wrappers give the kernel the
 * C signatures of auto_f2c.h.  FUNC and STPNT are required; a missing BCND,
 * ICND, FOPT or PVLS (weak symbol left unresolved) acts as an empty routine.
 * GETP is provided for PVLS (DOUBLE PRECISION GETP(CODE, IC, U)).
 */
#define ABK_KERNEL_SIDE
#include "auto_f2c.h"

#include <stddef.h>

extern void func_(const integer *ndim, const doublereal *u, const integer *icp,
                  const doublereal *par, const integer *ijac, doublereal *f,
                  doublereal *dfdu, doublereal *dfdp);
extern void stpnt_(const integer *ndim, doublereal *u, doublereal *par, const doublereal *t);
extern void bcnd_(const integer *ndim, const doublereal *par, const integer *icp,
                  const integer *nbc, const doublereal *u0, const doublereal *u1,
                  doublereal *fb, const integer *ijac, doublereal *dbc) __attribute__((weak));
extern void icnd_(const integer *ndim, const doublereal *par, const integer *icp,
                  const integer *nint, const doublereal *u, const doublereal *uold,
                  const doublereal *udot, const doublereal *upold, doublereal *fi,
                  const integer *ijac, doublereal *dint) __attribute__((weak));
extern void fopt_(const integer *ndim, const doublereal *u, const integer *icp,
                  const doublereal *par, const integer *ijac, doublereal *fs,
                  doublereal *dfdu, doublereal *dfdp) __attribute__((weak));
extern void pvls_(const integer *ndim, const doublereal *u, doublereal *par)
    __attribute__((weak));
/* the kernel's getp; weak so that a user-file-only library (kernel=False) links */
extern doublereal getp(const char *code, integer ic, const doublereal *u) __attribute__((weak));

static int f_func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
                  integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    func_(&ndim, u, icp, par, &ijac, f, dfdu, dfdp);
    return 0;
}

static int f_stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    stpnt_(&ndim, u, par, &t);
    return 0;
}

static int f_bcnd(integer ndim, const doublereal *par, const integer *icp, integer nbc,
                  const doublereal *u0, const doublereal *u1, integer ijac, doublereal *f,
                  doublereal *dbc)
{
    if (bcnd_) bcnd_(&ndim, par, icp, &nbc, u0, u1, f, &ijac, dbc);
    return 0;
}

static int f_icnd(integer ndim, const doublereal *par, const integer *icp, integer nint,
                  const doublereal *u, const doublereal *uold, const doublereal *udot,
                  const doublereal *upold, integer ijac, doublereal *fi, doublereal *dint)
{
    if (icnd_) icnd_(&ndim, par, icp, &nint, u, uold, udot, upold, fi, &ijac, dint);
    return 0;
}

static int f_fopt(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
                  integer ijac, doublereal *fs, doublereal *dfdu, doublereal *dfdp)
{
    if (fopt_) fopt_(&ndim, u, icp, par, &ijac, fs, dfdu, dfdp);
    return 0;
}

static int f_pvls(integer ndim, const doublereal *u, doublereal *par)
{
    if (pvls_) pvls_(&ndim, u, par);
    return 0;
}

/* GETP(CODE, IC, U) as gfortran calls it: the CHARACTER length comes last, by value */
doublereal getp_(const char *code, const integer *ic, const doublereal *u, size_t len)
{
    char buf[8] = {0};
    size_t n = len < sizeof buf - 1 ? len : sizeof buf - 1;
    memcpy(buf, code, n);
    while (n > 0 && buf[n - 1] == ' ') buf[--n] = '\0';
    return getp ? getp(buf, *ic, u) : NAN;
}

const user_function_list user = {f_func, f_stpnt, f_bcnd, f_icnd, f_fopt, f_pvls, 0};
