/* hopf2: two uncoupled oscillators on the trivial equilibrium u = 0,
 *   pair 1: rate a1 = PAR(1) - 0.3,          frequency 1
 *   pair 2: rate a2 = s (PAR(1) - 0.31),     frequency 2
 * s = +1: both pairs turn unstable within 0.01 (two Hopf points in one step,
 * the unstable count jumps by 4); s = -1 (compile with -DHOPF_BACK): pair 1
 * turns unstable as pair 2 turns stable, so the unstable count does not
 * change over the step at all -- only the pair structure shows the two
 * Hopf points. */
#include "auto_f2c.h"

#ifdef HOPF_BACK
#define S2 (-1.0)
#else
#define S2 (1.0)
#endif

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double a1 = par[0] - 0.3, a2 = S2 * (par[0] - 0.31);
    f[0] = a1 * u[0] - 1.0 * u[1];
    f[1] = 1.0 * u[0] + a1 * u[1];
    f[2] = a2 * u[2] - 2.0 * u[3];
    f[3] = 2.0 * u[2] + a2 * u[3];
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = 0.0;
    for (int i = 0; i < ndim; i++) u[i] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
