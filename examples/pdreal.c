/* pdreal: a period doubling where the multipliers of a complex pair turn real and one of
 * them leaves the unit circle through -1 within a small change of the parameter (issue 22,
 * class 2).  A planar oscillator with circular cycles
 *   x' = x g - y,  y' = y g + x,  g = p1 - r^2   (r^2 = x^2 + y^2 = p1 on the cycles, T = 2 pi)
 * drives a transverse plane that z = 0 leaves alone:
 *   z' = [-q I + [[x, y], [y, -x]] + (1/2 + k) J] z        (J = [[0, -1], [1, 0]]),
 * q = PAR(2), k = PAR(3).  In the frame turning by half the oscillator's angle the z
 * equation has constant coefficients, A = [[-q + r, -k], [k, -q - r]], and the frame turns
 * by pi over a period, so the z multipliers are -exp((-q +- sqrt(r^2 - k^2)) T):
 * a complex pair of modulus exp(-q T) < 1 for p1 < k^2, a real pair for p1 > k^2, and a
 * period doubling, -exp((-q + sqrt(p1 - k^2)) T) = -1, at p1 = k^2 + q^2. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    double x = u[0], y = u[1], z1 = u[2], z2 = u[3];
    double p1 = par[0], q = par[1], k = par[2];
    double g = p1 - (x * x + y * y), c = 0.5 + k;
    f[0] = x * g - y;
    f[1] = y * g + x;
    f[2] = (x - q) * z1 + y * z2 - c * z2;
    f[3] = y * z1 - (x + q) * z2 + c * z1;
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)t;
    par[0] = -0.2;
    par[1] = 0.05;
    par[2] = 0.5;
    for (int i = 0; i < ndim; i++) u[i] = 0.0;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
