/* lor: the Lorenz equations, r = PAR(1), sigma = PAR(2) = 10, b = PAR(3) = 8/3
 *   x' = sigma (y - x),  y' = r x - y - x z,  z' = x y - b z
 * stpnt: the non-trivial equilibrium C+ = (sqrt(b (r-1)), sqrt(b (r-1)), r-1) at r = 2. */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    double x = u[0], y = u[1], z = u[2], r = par[0], s = par[1], b = par[2];
    f[0] = s * (y - x);
    f[1] = r * x - y - x * z;
    f[2] = x * y - b * z;
    if (ijac == 0) return 0;
#define J(i, j) dfdu[(i) + (j) * ndim]
    J(0, 0) = -s;    J(0, 1) = s;   J(0, 2) = 0;
    J(1, 0) = r - z; J(1, 1) = -1;  J(1, 2) = -x;
    J(2, 0) = y;     J(2, 1) = x;   J(2, 2) = -b;
#undef J
    if (ijac == 1) return 0;
#define P(i, j) dfdp[(i) + (j) * ndim]
    P(0, 0) = 0; P(1, 0) = x; P(2, 0) = 0;
    P(0, 1) = y - x; P(1, 1) = 0; P(2, 1) = 0;
    P(0, 2) = 0; P(1, 2) = 0; P(2, 2) = -z;
#undef P
    return 0;
}

int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    double r = 2.0, s = 10.0, b = 8.0 / 3.0;
    par[0] = r;
    par[1] = s;
    par[2] = b;
    u[0] = sqrt(b * (r - 1));
    u[1] = sqrt(b * (r - 1));
    u[2] = r - 1;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
