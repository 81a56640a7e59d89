/*
 * hopf_nf.c -- test problems with exactly known periodic orbits, in the
 * AUTO C user interface (builds against the bundled kernel and against a
 * stock AUTO-07p alike).  The problem is chosen by NDIM:
 *
 * NDIM = 2: the Hopf normal form, mu = PAR(1),
 *     x' = mu x - y - x (x^2 + y^2),   y' = x + mu y - y (x^2 + y^2).
 *   Hopf point at mu = 0; orbits of radius sqrt(mu), period 2 pi, and the
 *   nontrivial Floquet multiplier exp(-4 pi mu).
 *   PAR(2) > 0 makes func return NaN for mu > PAR(2) (error-path test).
 *
 * NDIM = 3: a pitchfork of cycles, lambda = PAR(1): (x, y) as below (the unit
 * circle), z' = lambda z - z^3.  Along z = 0 the multipliers are 1,
 * exp(-4 pi), exp(2 pi lambda): a BP of cycles at lambda = 0 (orbits with
 * z = +-sqrt(lambda) branch off).
 *
 * NDIM = 4: a period-doubling model, lambda = PAR(1).  (x, y) is the Hopf
 * normal form at mu = 1 (unit circle, theta = t, period 2 pi); (a, b) obeys,
 * in a frame turning at half the orbit's angle (w = R(theta/2)^T (a, b)),
 *     w' = diag(lambda, -1) w - |w|^2 w.
 *   Along the orbit the multipliers are 1, exp(-4 pi), -exp(2 pi lambda),
 *   -exp(-2 pi): a PD at lambda = 0, from which period-doubled orbits with
 *   a^2 + b^2 = lambda and period 4 pi branch off (supercritical).
 *
 * NDIM = 5: a torus model, lambda = PAR(1), beta = PAR(4).  (x, y) as above,
 *     (a, b)' = [[lambda, -beta], [beta, lambda]] (a, b) - (a^2 + b^2)(a, b),
 *     z' = -z.
 *   Multipliers 1, exp(-4 pi), exp(-2 pi), exp(2 pi (lambda +- i beta)):
 *   a torus bifurcation at lambda = 0 with angle 2 pi beta (mod 2 pi).
 *
 * Analytic derivatives are provided (JAC = 1 uses them).
 */
#include "auto_f2c.h"

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)icp;
    const double x = u[0], y = u[1];
    const double mu = (ndim == 2) ? par[0] : 1.0;
    const double r2 = x * x + y * y;
    f[0] = mu * x - y - x * r2;
    f[1] = x + mu * y - y * r2;
    if (ndim == 2 && par[1] > 0.0 && par[0] > par[1]) {
        f[0] = NAN;
        return 0;
    }
    if (ijac >= 1) {
        for (int k = 0; k < ndim * ndim; k++) dfdu[k] = 0.0;
        dfdu[0 + 0 * ndim] = mu - r2 - 2 * x * x;
        dfdu[0 + 1 * ndim] = -1.0 - 2 * x * y;
        dfdu[1 + 0 * ndim] = 1.0 - 2 * x * y;
        dfdu[1 + 1 * ndim] = mu - r2 - 2 * y * y;
    }
    if (ijac >= 2) {
        for (int k = 0; k < ndim * 36; k++) dfdp[k] = 0.0;
        if (ndim == 2) {
            dfdp[0] = x;
            dfdp[1] = y;
        }
    }
    if (ndim == 3) {
        const double lam = par[0], z = u[2];
        f[2] = lam * z - z * z * z;
        if (ijac >= 1) dfdu[2 + 2 * ndim] = lam - 3 * z * z;
        if (ijac >= 2) dfdp[2] = z;
    } else if (ndim == 4) {
        const double lam = par[0];
        const double a = u[2], b = u[3];
        /* cos(theta), sin(theta) from the point on the (attracting) unit circle */
        const double r = sqrt(r2);
        const double c = x / r, s = y / r;
        const double p = 0.5 * (lam - 1.0), q = 0.5 * (lam + 1.0);
        const double w2 = a * a + b * b;
        /* A = p I + q [[c, s], [s, -c]] + (1/2) [[0, -1], [1, 0]] */
        const double A00 = p + q * c, A01 = q * s - 0.5, A10 = q * s + 0.5, A11 = p - q * c;
        f[2] = A00 * a + A01 * b - w2 * a;
        f[3] = A10 * a + A11 * b - w2 * b;
        if (ijac >= 1) {
            /* d(c, s)/d(x, y) */
            const double r3 = r * r * r;
            const double cx = y * y / r3, cy = -x * y / r3, sx = -x * y / r3, sy = x * x / r3;
            dfdu[2 + 0 * ndim] = q * (cx * a + sx * b);
            dfdu[2 + 1 * ndim] = q * (cy * a + sy * b);
            dfdu[3 + 0 * ndim] = q * (sx * a - cx * b);
            dfdu[3 + 1 * ndim] = q * (sy * a - cy * b);
            dfdu[2 + 2 * ndim] = A00 - w2 - 2 * a * a;
            dfdu[2 + 3 * ndim] = A01 - 2 * a * b;
            dfdu[3 + 2 * ndim] = A10 - 2 * a * b;
            dfdu[3 + 3 * ndim] = A11 - w2 - 2 * b * b;
        }
        if (ijac >= 2) {
            /* dp/dlam = dq/dlam = 1/2 */
            dfdp[2] = 0.5 * (1.0 + c) * a + 0.5 * s * b;
            dfdp[3] = 0.5 * s * a + 0.5 * (1.0 - c) * b;
        }
    } else if (ndim == 5) {
        const double lam = par[0], beta = par[3];
        const double a = u[2], b = u[3], z = u[4];
        const double w2 = a * a + b * b;
        f[2] = lam * a - beta * b - w2 * a;
        f[3] = beta * a + lam * b - w2 * b;
        f[4] = -z;
        if (ijac >= 1) {
            dfdu[2 + 2 * ndim] = lam - w2 - 2 * a * a;
            dfdu[2 + 3 * ndim] = -beta - 2 * a * b;
            dfdu[3 + 2 * ndim] = beta - 2 * a * b;
            dfdu[3 + 3 * ndim] = lam - w2 - 2 * b * b;
            dfdu[4 + 4 * ndim] = -1.0;
        }
        if (ijac >= 2) {
            dfdp[2] = a;
            dfdp[3] = b;
            dfdp[2 + 3 * ndim] = -b;
            dfdp[3 + 3 * ndim] = a;
        }
    }
    return 0;
}

/* IRS = 0 starts: an exact orbit of the chosen problem */
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    const double th = 2.0 * M_PI * t;
    if (ndim == 2) {
        par[0] = 0.25;
        u[0] = 0.5 * cos(th);
        u[1] = 0.5 * sin(th);
    } else {
        par[0] = -0.5;
        u[0] = cos(th);
        u[1] = sin(th);
        for (int i = 2; i < ndim; i++) u[i] = 0.0;
        if (ndim == 5) par[3] = 0.3;
    }
    par[10] = 2.0 * M_PI;
    return 0;
}

int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
