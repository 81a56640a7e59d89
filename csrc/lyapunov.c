/*
 * lyapunov.c -- the first Lyapunov coefficient of a Hopf point.
 *
 * Kuznetsov, Elements of Applied Bifurcation Theory (3rd ed.), eq. (10.61):
 * with A q = i omega q, A^T p = -i omega p, <q, q> = 1, <p, q> = 1
 * (<x, y> = sum conj(x_k) y_k) and F(u + x) = F(u) + A x + B(x,x)/2 +
 * C(x,x,x)/6 + ...,
 *   l1 = Re[ <p, C(q,q,qb)> - 2 <p, B(q, A^-1 B(q,qb))>
 *            + <p, B(qb, (2 i omega I - A)^-1 B(q,q))> ] / (2 omega).
 * l1 < 0: the Hopf point is supercritical (stable cycles are born), l1 > 0:
 * subcritical.  The quadratic and cubic forms are central differences of F
 * along real unit directions, complex arguments by multilinearity and
 * polarisation.  Both differences are Richardson-extrapolated (h and 2h), so
 * both are exact up to rounding for polynomials of degree <= 5 (the Hopf and
 * Bautin normal forms), and their steps can be large (1e-3, 1e-2) where the
 * rounding of F is divided by h^2 and h^3: l1 is a sum of terms that cancel
 * at a generalized Hopf point, and its error there is its location's.
 */
#include "loci.h"
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define H2 1e-3   /* second differences, Richardson-extrapolated (stencil to 2 H2) */
#define H3 1e-2   /* third differences, Richardson-extrapolated (stencil to 4 H3) */

typedef struct {
    abk_work *w;
    int n;
    const double *u, *par;
    double *up, *f1, *f2, *f0, *acc, *e;   /* [n] scratch */
} mlin;

static double nrm(int n, const double *x)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) s += x[i] * x[i];
    return sqrt(s);
}

static double dot(int n, const double *a, const double *b)
{
    double s = 0.0;
    for (int i = 0; i < n; i++) s += a[i] * b[i];
    return s;
}

/* The step h x rounded, component by component, to a power-of-two grid on
 * which u + k e is exact for every |k| <= kmax (the grid spacing is the ulp
 * of the largest |u_i + k e_i|): the differences then see exactly the steps
 * they divide by.  Rounded in the floating-point sum instead, each shifted
 * point is off by up to half an ulp of u, an error F_u delta that a second
 * difference divides by h^2 and a third by h^3: on ab near its generalized
 * Hopf point (u2 = 6.9, F_u ~ 13) most of l1's 1e-6 noise with the earlier
 * steps 1e-4 / 2e-3, and still a part of its 3e-8 with the present ones (4e-8
 * without the grid).  The rounded step differs from h x by an ulp of u, a
 * relative 1e-13 of the direction. */
static void grid_step(const mlin *m, double h, const double *x, int kmax, double *e)
{
    for (int i = 0; i < m->n; i++) {
        const double hx = h * x[i];
        int ex;
        frexp(fabs(m->u[i]) + kmax * fabs(hx), &ex);
        const double g = ldexp(1.0, ex - 53);
        e[i] = nearbyint(hx / g) * g;
    }
}

/* F(u + k e) into out */
static int fshift(mlin *m, int k, const double *e, double *out)
{
    for (int i = 0; i < m->n; i++) m->up[i] = m->u[i] + k * e[i];
    return abk_call_func(m->w, m->up, m->par, 0, out, NULL, NULL);
}

/* B(x, x) for any x (scaled to a unit direction inside): the central second
 * difference at h and 2h, Richardson-extrapolated (error O(h^4); rounding
 * eps |F| / h^2, so h can be ten times the plain difference's eps^(1/4)) */
static int quad(mlin *m, const double *x, double *out)
{
    const int n = m->n;
    double s = nrm(n, x);
    if (!(s > 0)) {
        memset(out, 0, sizeof(double) * n);
        return ABK_OK;
    }
    double *xh = m->acc;
    for (int i = 0; i < n; i++) xh[i] = x[i] / s;
    grid_step(m, H2, xh, 2, m->e);
    memset(out, 0, sizeof(double) * n);
    for (int pass = 0; pass < 2; pass++) {
        const int k = pass == 0 ? 1 : 2;
        const double wgt = pass == 0 ? 4.0 / 3.0 : -1.0 / 3.0, hk = k * H2;
        int rc = fshift(m, k, m->e, m->f1);
        if (rc == ABK_OK) rc = fshift(m, -k, m->e, m->f2);
        if (rc != ABK_OK) return rc;
        for (int i = 0; i < n; i++) out[i] += wgt * (m->f1[i] - 2.0 * m->f0[i] + m->f2[i]) / (hk * hk);
    }
    for (int i = 0; i < n; i++) out[i] *= s * s;
    return ABK_OK;
}

/* C(x, x, x), Richardson-extrapolated third difference */
static int cubic(mlin *m, const double *x, double *out)
{
    const int n = m->n;
    double s = nrm(n, x);
    memset(out, 0, sizeof(double) * n);
    if (!(s > 0)) return ABK_OK;
    double *xh = m->acc;
    for (int i = 0; i < n; i++) xh[i] = x[i] / s;
    grid_step(m, H3, xh, 4, m->e);
    for (int pass = 0; pass < 2; pass++) {
        const int k = pass == 0 ? 1 : 2;
        const double h = k * H3, wgt = pass == 0 ? 4.0 / 3.0 : -1.0 / 3.0;
        static const int st[4] = {2, 1, -1, -2};
        static const double cf[4] = {1.0, -2.0, 2.0, -1.0};
        for (int j = 0; j < 4; j++) {
            int rc = fshift(m, st[j] * k, m->e, m->f1);
            if (rc != ABK_OK) return rc;
            for (int i = 0; i < n; i++) out[i] += wgt * cf[j] * m->f1[i] / (2.0 * h * h * h);
        }
    }
    for (int i = 0; i < n; i++) out[i] *= s * s * s;
    return ABK_OK;
}

/* B(x, y) = [B(x+y, x+y) - B(x-y, x-y)] / 4 */
static int bilin(mlin *m, const double *x, const double *y, double *out, double *t1, double *t2)
{
    const int n = m->n;
    double sx = nrm(n, x), sy = nrm(n, y);
    memset(out, 0, sizeof(double) * n);
    if (!(sx > 0) || !(sy > 0)) return ABK_OK;
    double *d = t2;
    for (int i = 0; i < n; i++) d[i] = x[i] / sx + y[i] / sy;
    int rc = quad(m, d, t1);
    if (rc != ABK_OK) return rc;
    for (int i = 0; i < n; i++) out[i] = t1[i];
    for (int i = 0; i < n; i++) d[i] = x[i] / sx - y[i] / sy;
    rc = quad(m, d, t1);
    if (rc != ABK_OK) return rc;
    for (int i = 0; i < n; i++) out[i] = 0.25 * sx * sy * (out[i] - t1[i]);
    return ABK_OK;
}

/* The complex null vectors q of A - i omega and p of A^T + i omega, as real
 * pairs (qr, qi), (pr, pi).  The real 2n x 2n form of A - i omega is
 * M = [A  wI; -wI  A]; that of A^T + i omega is M^T.  At a Hopf point M has a
 * two-dimensional null space (the real forms of c q for complex c), and every
 * vector of it serves: l1 below does not depend on the phase of q.  So one LU
 * of M and a few steps of inverse iteration (M x = x_prev, M^T y = y_prev)
 * give both vectors, where full SVDs of M and M^T cost some 20 times more:
 * with the next singular values O(1) and the null pair at the rounding level
 * (or at the location error of the Hopf point), each step shrinks the
 * components outside the null space by their ratio.  An exactly zero pivot
 * is replaced by a rounding-size one, as inverse iteration allows. */
static int complex_nulls(int n, const double *A, double omega, double *qr, double *qi,
                         double *pr, double *pi)
{
    const int n2 = 2 * n;
    double *M = malloc(((size_t)n2 * n2 + 2 * (size_t)n2) * sizeof(double));
    int *ip = malloc((size_t)n2 * sizeof(int));
    if (!M || !ip) {
        free(M); free(ip);
        return ABK_ERR_NOMEM;
    }
    double *x = M + (size_t)n2 * n2, *y = x + n2;
    memset(M, 0, sizeof(double) * (size_t)n2 * n2);
    double amax = fabs(omega);
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            const double a = A[i + (size_t)j * n];
            M[i + (size_t)j * n2] = a;
            M[(i + n) + (size_t)(j + n) * n2] = a;
            amax = fmax(amax, fabs(a));
        }
    for (int i = 0; i < n; i++) {
        M[i + (size_t)(i + n) * n2] = omega;
        M[(i + n) + (size_t)i * n2] = -omega;
    }
    int info = abk_lu_factor(n2, M, n2, ip);
    if (info < 0) {
        free(M); free(ip);
        return ABK_ERR_LAPACK;
    }
    const double tiny = 1e-16 * (amax > 0 ? amax : 1.0);
    for (int k = 0; k < n2; k++) {
        double *d = &M[k + (size_t)k * n2];
        if (fabs(*d) < tiny) *d = *d < 0 ? -tiny : tiny;
    }
    /* a start with components along everything (deterministic) */
    for (int k = 0; k < n2; k++) x[k] = y[k] = 1.0 + 0.5 * sin(1.7 * k + 0.3);
    int rc = ABK_OK;
    for (int it = 0; it < 3 && rc == ABK_OK; it++) {
        if (abk_lu_solve(n2, M, n2, ip, x, 1) != 0 || abk_lu_solve_t(n2, M, n2, ip, y, 1) != 0) {
            rc = ABK_ERR_LAPACK;
            break;
        }
        double sx = nrm(n2, x), sy = nrm(n2, y);
        if (!(sx > 0) || !(sy > 0) || !isfinite(sx) || !isfinite(sy)) {
            rc = ABK_ERR_LAPACK;
            break;
        }
        for (int k = 0; k < n2; k++) {
            x[k] /= sx;
            y[k] /= sy;
        }
    }
    for (int j = 0; j < n; j++) {
        qr[j] = x[j];
        qi[j] = x[j + n];
        pr[j] = y[j];
        pi[j] = y[j + n];
    }
    free(M);
    free(ip);
    return rc;
}

int abk_lyapunov1(abk_work *w, const double *u, const double *par, double omega, double *l1)
{
    const int n = w->s.ndim;
    *l1 = NAN;
    if (!(omega > 0.0) || n < 2) return ABK_OK;
    size_t nn = (size_t)n * n;
    double *blk = calloc(nn * 3 + (size_t)n * 24, sizeof(double));
    int *ipiv = calloc((size_t)2 * n, sizeof(int));
    if (!blk || !ipiv) {
        free(blk); free(ipiv);
        return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the Lyapunov coefficient");
    }
    double *A = blk, *LU = A + nn, *dfdp = LU + nn, *v = dfdp + nn;
    double *a = v, *b = a + n, *pr = b + n, *pi = pr + n, *t1 = pi + n, *t2 = t1 + n, *t3 = t2 + n;
    double *r = t3 + n, *zr = r + n, *zi = zr + n, *sr = zi + n, *si = sr + n, *g = si + n;
    double *h = g + n;
    mlin m = {w, n, u, par, h, h + n, h + 2 * n, h + 3 * n, h + 4 * n, h + 5 * n};
    /* h .. h + 6n are mlin scratch; g2 below uses the last block */
    double *g2 = h + 6 * n;
    int rc = abk_call_func(w, u, par, 1, m.f0, A, NULL);
    (void)dfdp;
    if (rc != ABK_OK) goto out;
    rc = complex_nulls(n, A, omega, a, b, pr, pi);
    if (rc != ABK_OK) {
        rc = abk_fail(w, rc, "eigenvectors for the Lyapunov coefficient failed");
        goto out;
    }
    double qn = sqrt(dot(n, a, a) + dot(n, b, b));
    for (int i = 0; i < n; i++) {
        a[i] /= qn;
        b[i] /= qn;
    }
    /* <p, q> = pr.a + pi.b + i (pr.b - pi.a); scale p by 1 / conj(<p,q>) */
    double cr = dot(n, pr, a) + dot(n, pi, b), ci = dot(n, pr, b) - dot(n, pi, a);
    double d2 = cr * cr + ci * ci;
    if (!(d2 > 0)) goto out;
    /* alpha = 1/conj(c) = c / |c|^2 = (cr + i ci)/d2 */
    for (int i = 0; i < n; i++) {
        double xr = pr[i], xi = pi[i];
        pr[i] = (cr * xr - ci * xi) / d2;
        pi[i] = (cr * xi + ci * xr) / d2;
    }
    double term = 0.0;
    /* <p, C(q,q,qb)>: Re = C(aaa) + C(abb), Im = C(aab) + C(bbb) */
    double *Ca = t1, *Cb = t2, *Cp = t3, *Cm = g;
    if ((rc = cubic(&m, a, Ca)) != ABK_OK) goto out;
    if ((rc = cubic(&m, b, Cb)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) g2[i] = a[i] + b[i];
    if ((rc = cubic(&m, g2, Cp)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) g2[i] = a[i] - b[i];
    if ((rc = cubic(&m, g2, Cm)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) {
        double re = Ca[i] + (Cp[i] + Cm[i] - 2.0 * Ca[i]) / 6.0;
        double im = Cb[i] + (Cp[i] - Cm[i] - 2.0 * Cb[i]) / 6.0;
        term += pr[i] * re + pi[i] * im;
    }
    /* r = A^-1 B(q, qb), B(q, qb) = B(a,a) + B(b,b) */
    if ((rc = quad(&m, a, t1)) != ABK_OK) goto out;
    if ((rc = quad(&m, b, t2)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) r[i] = t1[i] + t2[i];
    /* B(q, q) = B(a,a) - B(b,b) + 2 i B(a,b) */
    for (int i = 0; i < n; i++) zr[i] = t1[i] - t2[i];
    if ((rc = bilin(&m, a, b, zi, t1, t2)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) zi[i] *= 2.0;
    memcpy(LU, A, sizeof(double) * nn);
    if (abk_lu_factor(n, LU, n, ipiv) != 0) goto out;   /* a zero eigenvalue too: l1 undefined */
    abk_lu_solve(n, LU, n, ipiv, r, 1);
    /* -2 <p, B(q, r)>, B(q, r) = B(a, r) + i B(b, r) */
    if ((rc = bilin(&m, a, r, t3, t1, t2)) != ABK_OK) goto out;
    if ((rc = bilin(&m, b, r, g, t1, t2)) != ABK_OK) goto out;
    for (int i = 0; i < n; i++) term -= 2.0 * (pr[i] * t3[i] + pi[i] * g[i]);
    /* s = (2 i w - A)^-1 B(q,q): real form [[-A, -2w I], [2w I, -A]] */
    {
        int n2 = 2 * n;
        double *M2 = calloc((size_t)n2 * n2, sizeof(double));
        double *rhs = calloc((size_t)n2, sizeof(double));
        int *ip2 = calloc((size_t)n2, sizeof(int));
        if (!M2 || !rhs || !ip2) {
            free(M2); free(rhs); free(ip2);
            rc = abk_fail(w, ABK_ERR_NOMEM, "out of memory for the Lyapunov coefficient");
            goto out;
        }
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) {
                M2[i + (size_t)j * n2] = -A[i + (size_t)j * n];
                M2[(i + n) + (size_t)(j + n) * n2] = -A[i + (size_t)j * n];
            }
        for (int i = 0; i < n; i++) {
            M2[i + (size_t)(i + n) * n2] = -2.0 * omega;
            M2[(i + n) + (size_t)i * n2] = 2.0 * omega;
            rhs[i] = zr[i];
            rhs[i + n] = zi[i];
        }
        int sing = abk_lu_factor(n2, M2, n2, ip2);
        if (sing == 0) abk_lu_solve(n2, M2, n2, ip2, rhs, 1);
        for (int i = 0; i < n; i++) {
            sr[i] = rhs[i];
            si[i] = rhs[i + n];
        }
        free(M2); free(rhs); free(ip2);
        if (sing != 0) goto out;   /* 2 i omega is an eigenvalue (1:2 resonance): undefined */
    }
    /* <p, B(qb, s)>, B(qb, s) = B(a,sr) + B(b,si) + i (B(a,si) - B(b,sr)) */
    {
        double *bar = zr, *bbi = zi, *bai = r, *bbr = g;
        if ((rc = bilin(&m, a, sr, bar, t1, t2)) != ABK_OK) goto out;
        if ((rc = bilin(&m, b, si, bbi, t1, t2)) != ABK_OK) goto out;
        if ((rc = bilin(&m, a, si, bai, t1, t2)) != ABK_OK) goto out;
        if ((rc = bilin(&m, b, sr, bbr, t1, t2)) != ABK_OK) goto out;
        for (int i = 0; i < n; i++) term += pr[i] * (bar[i] + bbi[i]) + pi[i] * (bai[i] - bbr[i]);
    }
    *l1 = term / (2.0 * omega);
out:
    free(blk);
    free(ipiv);
    return rc;
}

int abk_quadform(abk_work *w, const double *u, const double *par, const double *x, double *out)
{
    const int n = w->s.ndim;
    double *s = calloc((size_t)n * 6, sizeof(double));
    if (!s) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for a second derivative");
    mlin m = {w, n, u, par, s, s + n, s + 2 * n, s + 3 * n, s + 4 * n, s + 5 * n};
    int rc = abk_call_func(w, u, par, 0, m.f0, NULL, NULL);
    if (rc == ABK_OK) rc = quad(&m, x, out);
    free(s);
    return rc;
}
