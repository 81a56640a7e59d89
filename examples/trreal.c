/* trreal: a torus bifurcation where a real pair of multipliers turns complex and the pair
 * leaves the unit circle within a small change of the parameter (issue 22, class 2; the
 * counterpart of pdreal.c).  The planar oscillator x' = x g - y, y' = y g + x,
 * g = p1 - r^2 (circles r^2 = p1, T = 2 pi) drives a transverse plane:
 *   z' = [(-q + a r^2) I + c [[x, y], [y, -x]] + (1/2 + r^2) J] z   (J = [[0, -1], [1, 0]]),
 * q = PAR(2), a = PAR(3), c = PAR(4).  In the frame turning by half the oscillator's angle,
 * A = [[s + c r, -r^2], [r^2, s - c r]], s = -q + a r^2, eigenvalues s +- r sqrt(c^2 - r^2),
 * and the frame turns by pi per period: the z multipliers are
 *   -exp((s +- r sqrt(c^2 - p1)) T)         (real, p1 < c^2; both inside the circle here),
 *   -exp(s T) exp(+-i r sqrt(p1 - c^2) T)   (complex, p1 > c^2),
 * so the pair turns complex at p1 = c^2 = 0.25 and crosses the unit circle (a torus
 * bifurcation) at s = 0: p1 = q / a = 0.255. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z1 = u[2], z2 = u[3];
    double p1 = par[0], q = par[1], a = par[2], c = par[3];
    double r2 = x * x + y * y, g = p1 - r2, s = -q + a * r2, w = 0.5 + r2;
    f[0] = x * g - y;
    f[1] = y * g + x;
    f[2] = (s + c * x) * z1 + c * y * z2 - w * z2;
    f[3] = c * y * z1 + (s - c * x) * z2 + w * z1;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = -0.2;
    par[1] = 1.02;
    par[2] = 4.0;
    par[3] = 0.5;
    for (int i = 0; i < ndim; i++) u[i] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
