/*
 * floquet.c -- multipliers of a long matrix product by factor-wise
 * orthogonal iteration (see floquet.h).
 */
#include "floquet.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FLQ_MAX_SWEEPS 40
#define FLQ_MIN_SWEEPS 2
#define FLQ_LOG_TOL (-25.3)       /* log(1e-11): decoupling tolerance on Q0^T Q */
#define FLQ_LOG_GAP 6.907755279   /* log(1e3): groups closer than this are resolved jointly */
#define FLQ_LOG_ZERO (-745.0)     /* log of an exactly zero diagonal entry */

struct abk_floquet_ws {
    int n, Nmax, lwork;
    double *Q, *Q0, *Y, *Z, *tau, *work, *R, *lg;
    double *P, *T, *W, *wr, *wi;
    int *cut;
};

abk_floquet_ws *abk_floquet_new(int n, int N)
{
    if (n < 1 || N < 1) return NULL;
    abk_floquet_ws *ws = calloc(1, sizeof *ws);
    if (!ws) return NULL;
    ws->n = n;
    ws->Nmax = N;
    ws->lwork = 64 * n + 64;
    const size_t nn = (size_t)n * n;
    ws->Q = calloc(nn, sizeof(double));
    ws->Q0 = calloc(nn, sizeof(double));
    ws->Y = calloc(nn, sizeof(double));
    ws->Z = calloc(nn, sizeof(double));
    ws->P = calloc(nn, sizeof(double));
    ws->T = calloc(nn, sizeof(double));
    ws->W = calloc(nn, sizeof(double));
    ws->tau = calloc((size_t)n, sizeof(double));
    ws->wr = calloc((size_t)n, sizeof(double));
    ws->wi = calloc((size_t)n, sizeof(double));
    ws->lg = calloc((size_t)n, sizeof(double));
    ws->cut = calloc((size_t)n + 1, sizeof(int));
    ws->work = calloc((size_t)ws->lwork, sizeof(double));
    ws->R = calloc(nn * (size_t)N, sizeof(double));
    if (!ws->Q || !ws->Q0 || !ws->Y || !ws->Z || !ws->P || !ws->T || !ws->W || !ws->tau ||
        !ws->wr || !ws->wi || !ws->lg || !ws->cut || !ws->work || !ws->R) {
        abk_floquet_free(ws);
        return NULL;
    }
    return ws;
}

void abk_floquet_free(abk_floquet_ws *ws)
{
    if (!ws) return;
    free(ws->Q); free(ws->Q0); free(ws->Y); free(ws->Z); free(ws->P); free(ws->T);
    free(ws->W); free(ws->tau); free(ws->wr); free(ws->wi); free(ws->lg); free(ws->cut);
    free(ws->work); free(ws->R);
    free(ws);
}

/* One sweep Phi_j Q_j = Q_j+1 R_j over all factors; Q in/out. */
static int sweep(abk_floquet_ws *ws, int N, abk_factor_fn apply, void *ctx)
{
    const int n = ws->n;
    for (int k = 0; k < n; k++) ws->lg[k] = 0.0;
    for (int j = 0; j < N; j++) {
        if (apply(ctx, j, ws->Q, ws->Y) != 0) return -1;
        for (int k = 0; k < n * n; k++)
            if (!isfinite(ws->Y[k])) return -1;
        double *R = ws->R + (size_t)j * n * n;
        abk_dk_qr(n, ws->Y, ws->Q, R, ws->tau);
        for (int k = 0; k < n; k++) {
            const double d = fabs(R[k + k * n]);
            ws->lg[k] += (d > 0.0) ? log(d) : FLQ_LOG_ZERO;
        }
    }
    return 0;
}

/* Z = Q0^T Q */
static void overlap(abk_floquet_ws *ws)
{
    const int n = ws->n;
    for (int c = 0; c < n; c++)
        for (int r = 0; r < n; r++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += ws->Q0[k + r * n] * ws->Q[k + c * n];
            ws->Z[r + c * n] = s;
        }
}

/* cut[p] = 1 if the groups {0..p-1} and {p..n-1} are decoupled, i.e. the
 * block Z21 of the closing factor Z = Q0^T Q is negligible.  Dropping it
 * perturbs one (orthogonal, O(1)) factor of the cyclic product
 * Z R_N-1 ... R_0, which moves the multipliers relatively by about |Z21|
 * however far apart their magnitudes are (in the Schur complement of the
 * large group the huge coupling Z21 R12 cancels exactly).  Returns 1 if
 * every pair of neighbours farther apart than the joint-resolution gap is
 * decoupled (converged). */
static int find_cuts(abk_floquet_ws *ws)
{
    const int n = ws->n;
    int converged = 1;
    ws->cut[0] = ws->cut[n] = 1;
    for (int p = 1; p < n; p++) {
        double worst = -INFINITY;
        for (int k = 0; k < p; k++)
            for (int i = p; i < n; i++) {
                const double z = fabs(ws->Z[i + k * n]);
                if (z == 0.0) continue;
                if (log(z) > worst) worst = log(z);
            }
        ws->cut[p] = worst <= FLQ_LOG_TOL;
        if (!ws->cut[p] && fabs(ws->lg[p - 1] - ws->lg[p]) >= FLQ_LOG_GAP) converged = 0;
    }
    return converged;
}

static void put_multiplier(double lr, double li, double logscale, double *re, double *im,
                           double *logabs)
{
    const double a = hypot(lr, li);
    if (!(a > 0.0)) {
        *logabs = logscale + FLQ_LOG_ZERO;
        *re = 0.0;
        *im = 0.0;
        return;
    }
    const double lg = log(a) + logscale;
    const double cr = lr / a, ci = li / a;
    *logabs = lg;
    const double mag = exp(lg);   /* +inf when it overflows */
    *re = (cr == 0.0) ? 0.0 : mag * cr;
    *im = (ci == 0.0) ? 0.0 : mag * ci;
}

/* Eigenvalues of the group [a, b) from Z_gg times the product of the
 * diagonal blocks of the triangular factors (renormalised as it grows). */
static int group_eigs(abk_floquet_ws *ws, int N, int a, int b, double *re, double *im,
                      double *logabs)
{
    const int n = ws->n, g = b - a;
    double *P = ws->P, *T = ws->T, *W = ws->W;
    double logscale = 0.0;
    memset(P, 0, sizeof(double) * g * g);
    for (int k = 0; k < g; k++) P[k + k * g] = 1.0;
    for (int j = 0; j < N; j++) {
        const double *R = ws->R + (size_t)j * n * n;
        double mx = 0.0;
        for (int c = 0; c < g; c++)
            for (int r = 0; r < g; r++) {
                double s = 0.0;
                for (int k = r; k <= g - 1; k++) s += R[(a + r) + (size_t)(a + k) * n] * P[k + c * g];
                T[r + c * g] = s;
                if (fabs(s) > mx) mx = fabs(s);
            }
        if (!(mx > 0.0) || !isfinite(mx)) {
            if (!(mx > 0.0)) { logscale += FLQ_LOG_ZERO; mx = 1.0; }
            else return -1;
        }
        for (int k = 0; k < g * g; k++) P[k] = T[k] / mx;
        logscale += log(mx);
    }
    for (int c = 0; c < g; c++)
        for (int r = 0; r < g; r++) {
            double s = 0.0;
            for (int k = 0; k < g; k++) s += ws->Z[(a + r) + (size_t)(a + k) * n] * P[k + c * g];
            W[r + c * g] = s;
        }
    if (g == 1) {
        put_multiplier(W[0], 0.0, logscale, re + a, im + a, logabs + a);
        return 0;
    }
    int info = 0, one = 1;
    double dummy = 0.0;
    dgeev_("N", "N", &g, W, &g, ws->wr, ws->wi, &dummy, &one, &dummy, &one, ws->work,
           &ws->lwork, &info, 1, 1);
    if (info != 0) return -1;
    for (int k = 0; k < g; k++)
        put_multiplier(ws->wr[k], ws->wi[k], logscale, re + a + k, im + a + k, logabs + a + k);
    return 0;
}

int abk_floquet_product(abk_floquet_ws *ws, int N, abk_factor_fn apply, void *ctx,
                        double *re, double *im, double *logabs)
{
    const int n = ws->n;
    if (N < 1 || N > ws->Nmax) return -1;
    memset(ws->Q, 0, sizeof(double) * n * n);
    for (int k = 0; k < n; k++) ws->Q[k + k * n] = 1.0;
    for (int s = 1; s <= FLQ_MAX_SWEEPS; s++) {
        memcpy(ws->Q0, ws->Q, sizeof(double) * n * n);
        if (sweep(ws, N, apply, ctx) != 0) return -1;
        overlap(ws);
        const int conv = find_cuts(ws);
        if (conv && s >= FLQ_MIN_SWEEPS) break;
    }
    for (int a = 0; a < n;) {
        int b = a + 1;
        while (!ws->cut[b]) b++;
        if (group_eigs(ws, N, a, b, re, im, logabs) != 0) return -1;
        a = b;
    }
    return 0;
}

/* Phi_j Q = -B_j^-1 (A_j Q) */
static int bsys_factor(void *ctx, int j, const double *Q, double *Y)
{
    const abk_bsys *S = ctx;
    const int n = S->n;
    int ld = 0;
    const double *A = abk_bsys_A(S, j, &ld);
    for (int c = 0; c < n; c++)
        for (int r = 0; r < n; r++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += A[r + (size_t)k * ld] * Q[k + c * n];
            Y[r + c * n] = -s;
        }
    abk_dk_lu_solve(n, S->blu + (size_t)j * n * n, n, S->ipb + (size_t)j * n, Y, n, n);
    return 0;
}

int abk_floquet_bsys(abk_floquet_ws *ws, const abk_bsys *S, double *re, double *im,
                     double *logabs)
{
    if (!S->have_b || S->n != ws->n) return -1;
    /* an exactly singular B_j has no transfer matrix */
    for (int j = 0; j < S->N; j++) {
        const double *bl = S->blu + (size_t)j * S->n * S->n;
        for (int k = 0; k < S->n; k++)
            if (bl[k + k * S->n] == 0.0) return -1;
    }
    return abk_floquet_product(ws, S->N, bsys_factor, (void *)S, re, im, logabs);
}

/* Distance of mu from +1 measured on its Floquet exponent log(mu) =
 * log|mu| + i arg(mu): scale-free, finite for overflowing multipliers, and
 * it keeps a large trivial multiplier of an inaccurate long-period
 * monodromy (|mu| = 12, say) "nearer" to 1 than a tiny genuine one. */
static double dist_one(double re, double im, double lg)
{
    return hypot(lg, atan2(im, re));
}

/* distance of |mu| from 1 */
static double dist_circle(double lg)
{
    if (lg > 700.0) return 1e300 * (1.0 + lg / 1e4);
    return fabs(expm1(lg));
}

void abk_floquet_sort(int n, double *re, double *im, double *logabs)
{
    if (n < 1) return;
    int best = 0;
    for (int k = 1; k < n; k++)
        if (dist_one(re[k], im[k], logabs[k]) < dist_one(re[best], im[best], logabs[best]))
            best = k;
#define SWAP3(i, j) do { double t_; \
        t_ = re[i]; re[i] = re[j]; re[j] = t_; \
        t_ = im[i]; im[i] = im[j]; im[j] = t_; \
        t_ = logabs[i]; logabs[i] = logabs[j]; logabs[j] = t_; } while (0)
    SWAP3(0, best);
    /* insertion sort of the rest; complex pairs stay adjacent (Im > 0 first) */
    for (int i = 2; i < n; i++) {
        for (int k = i; k > 1; k--) {
            const double dk = dist_circle(logabs[k]), dp = dist_circle(logabs[k - 1]);
            int swap = dk < dp || (dk == dp && im[k] > im[k - 1]);
            if (!swap) break;
            SWAP3(k, k - 1);
        }
    }
#undef SWAP3
}

int abk_floquet_nins(int n, const double *logabs)
{
    if (n < 1) return 0;
    int nins = 1;
    const double lim = log1p(1e-5);
    for (int k = 1; k < n; k++)
        if (logabs[k] <= lim) nins++;
    return nins;
}

static int is_real(double re, double im)
{
    return im == 0.0 || fabs(im) <= 1e-10 * fabs(re);
}

void abk_floquet_tests(int n, const double *re, const double *im, const double *logabs,
                       double *pd, double *tr, double *angle)
{
    int npd = 0, ntr = 0, ipd = -1, itr = -1;
    for (int k = 1; k < n; k++) {
        if (is_real(re[k], im[k])) {
            if (re[k] < 0.0) {
                if (logabs[k] > 0.0) npd++;
                if (ipd < 0 || fabs(logabs[k]) < fabs(logabs[ipd])) ipd = k;
            }
        } else if (im[k] > 0.0) {
            if (logabs[k] > 0.0) ntr++;
            if (itr < 0 || fabs(logabs[k]) < fabs(logabs[itr])) itr = k;
        }
    }
    /* The PD function's sign is the parity of the real multipliers below -1; a complex pair
     * adds none.  Without a real negative multiplier it is +|mu + 1| of the complex one
     * nearest -1: a pair that turns real near -1 then has the same |mu + 1| on both sides,
     * and a pair that turns real and has one multiplier leave through -1 within one step is
     * a sign change (before, that step ran from "no PD function" to a negative one and the
     * PD went unseen). */
    if (ipd < 0) {
        double best = INFINITY;
        for (int k = 1; k < n; k++)
            if (!is_real(re[k], im[k]) && logabs[k] <= 700.0)
                best = fmin(best, hypot(re[k] + 1.0, im[k]));
        *pd = isfinite(best) ? best : NAN;
    } else {
        *pd = ((npd % 2) ? -1.0 : 1.0) * fmin(dist_circle(logabs[ipd]), 1e300);
    }
    /* TR likewise: without a complex pair, + the distance from the circle of the real
     * multiplier nearest it, so a real pair that turns complex and leaves the circle
     * within one step is a sign change (a pair that turns complex outside the circle is
     * one too, but its TR function does not vanish there and the location rejects it) */
    if (itr < 0) {
        double best = INFINITY;
        for (int k = 1; k < n; k++)
            if (is_real(re[k], im[k]) && logabs[k] <= 700.0) best = fmin(best, dist_circle(logabs[k]));
        *tr = isfinite(best) ? best : NAN;
    } else {
        *tr = ((ntr % 2) ? -1.0 : 1.0) * fmin(dist_circle(logabs[itr]), 1e300);
    }
    *angle = (itr < 0) ? NAN : atan2(im[itr], re[itr]);
}
