/* cyl: folds, period doublings and tori of cycles with closed-form loci
 * (issue 11: IPS = 2, ISW = 2).  A Bautin-type planar oscillator
 *   x' = x g - y w,  y' = y g + x w,  g = p1 + p2 r^2 - r^4,  w = 1 + r^2,
 * r^2 = x^2 + y^2, drives two transverse planes that z = w = 0 leaves alone:
 *   z' = [-q I + [[x, y], [y, -x]] + (w / 2) J] z      (J = [[0, -1], [1, 0]])
 *   v' = [[r^2 - s, -1], [1, r^2 - s]] v
 * (p1..p4 = PAR(1..4), q = p3, s = p4).  The cycles are circles r^2 = rho with
 * p1 + p2 rho - rho^2 = 0 and period T = 2 pi / (1 + rho); they are born at the
 * Hopf point p1 = 0.  On a circle the z-plane turns by half a revolution per
 * period relative to the frame of the matrix [[x, y], [y, -x]] (a reflection
 * about the angle theta / 2), so the z multipliers are -exp((-q +- r) T); the
 * v multipliers are exp((rho - s) T +- i T).  Hence, in closed form:
 *   fold of cycles (LPC)       p1 = -p2^2 / 4,    rho = p2 / 2
 *   period doubling (PD)       p1 = q^4 - p2 q^2, rho = q^2
 *   torus (TR)                 p1 = s^2 - p2 s,   rho = s, angle T = 2 pi / (1 + s). */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z1 = u[2], z2 = u[3], v1 = u[4], v2 = u[5];
    double p1 = par[0], p2 = par[1], q = par[2], s = par[3];
    double r2 = x * x + y * y, g = p1 + p2 * r2 - r2 * r2, w = 1.0 + r2;
    f[0] = x * g - y * w;
    f[1] = y * g + x * w;
    f[2] = (x - q) * z1 + y * z2 - 0.5 * w * z2;
    f[3] = y * z1 - (x + q) * z2 + 0.5 * w * z1;
    f[4] = (r2 - s) * v1 - v2;
    f[5] = (r2 - s) * v2 + v1;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = -0.5;
    par[1] = 1.0;
    par[2] = 0.9;
    par[3] = 1.2;
    for (int i = 0; i < ndim; i++) u[i] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
