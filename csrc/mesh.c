/*
 * mesh.c -- evaluation, interpolation and adaption of collocation meshes.
 */
#include "mesh.h"
#include "collocation.h"

#include <math.h>
#include <string.h>

void abk_mesh_uniform(int ntst, double *tm)
{
    for (int k = 0; k <= ntst; k++) tm[k] = (double)k / ntst;
}

void abk_mesh_tpoints(int ntst, int ncol, const double *tm, double *t)
{
    for (int j = 0; j < ntst; j++) {
        const double h = tm[j + 1] - tm[j];
        for (int k = 0; k < ncol; k++) t[j * ncol + k] = tm[j] + k * h / ncol;
    }
    t[ntst * ncol] = tm[ntst];
}

/* the interval j with tm[j] <= t < tm[j+1] (the last one for t >= tm[ntst-1]) */
static int find_interval(int ntst, const double *tm, double t)
{
    int lo = 0, hi = ntst - 1;
    while (lo < hi) {
        int mid = (lo + hi + 1) / 2;
        if (tm[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
}

void abk_mesh_eval(int n, int ntst, int ncol, const double *tm, const double *u,
                   int npts, const double *t, double *out)
{
    double l[ABK_NCOL_MAX + 1];
    for (int p = 0; p < npts; p++) {
        double tt = t[p];
        if (tt < tm[0]) tt = tm[0];
        if (tt > tm[ntst]) tt = tm[ntst];
        const int j = find_interval(ntst, tm, tt);
        const double h = tm[j + 1] - tm[j];
        const double s = (h > 0.0) ? (tt - tm[j]) / h : 0.0;
        abk_lagrange(ncol, s, l, NULL);
        const double *uj = u + (size_t)j * ncol * n;
        for (int c = 0; c < n; c++) {
            double v = 0.0;
            for (int k = 0; k <= ncol; k++) v += l[k] * uj[k * n + c];
            /* exact node hits keep the stored value (no rounding drift) */
            out[(size_t)p * n + c] = v;
        }
        for (int k = 0; k <= ncol; k++)
            if (s == (double)k / ncol) {
                memcpy(out + (size_t)p * n, uj + k * n, sizeof(double) * n);
                break;
            }
    }
}

void abk_mesh_interp(int n, int ntst, int ncol, const double *tm, const double *u,
                     int ntst2, int ncol2, const double *tm2, double *out, double *tbuf)
{
    abk_mesh_tpoints(ntst2, ncol2, tm2, tbuf);
    abk_mesh_eval(n, ntst, ncol, tm, u, ntst2 * ncol2 + 1, tbuf, out);
}

/* the old mesh's shape with ntst2 intervals (equal numbers of old intervals) */
static void map_mesh(int ntst, const double *tm, int ntst2, double *tm2)
{
    for (int k = 0; k <= ntst2; k++) {
        const double x = (double)k * ntst / ntst2;
        int jj = (int)floor(x);
        if (jj >= ntst) jj = ntst - 1;
        tm2[k] = tm[jj] + (x - jj) * (tm[jj + 1] - tm[jj]);
    }
}

int abk_mesh_adapt(int n, int ntst, int ncol, const double *tm, const double *u, int periodic,
                   int ntst2, double *tm2, double *scratch)
{
    abk_colloc c;
    const int m = ncol;
    double *D = scratch;                   /* ntst x n: m-th derivative per interval */
    double *jump = D + (size_t)ntst * n;   /* ntst+1: |u^(m+1)| estimate at mesh points */
    double *rho = jump + ntst + 1;         /* ntst: density per interval */
    double *F = rho + ntst;                /* ntst+1: cumulative */
    if (abk_colloc_init(&c, ncol) != 0) return -1;

    for (int j = 0; j < ntst; j++) {
        const double h = tm[j + 1] - tm[j];
        const double hm = pow(h, m);
        const double *uj = u + (size_t)j * m * n;
        for (int cc = 0; cc < n; cc++) {
            double s = 0.0;
            for (int k = 0; k <= m; k++) s += c.dm[k] * uj[k * n + cc];
            D[(size_t)j * n + cc] = (hm > 0.0) ? s / hm : 0.0;
        }
    }
    /* jumps of the m-th derivative at interior mesh points (and at t = 0 = 1
     * for periodic solutions), divided by the distance of the interval midpoints */
    for (int j = 0; j <= ntst; j++) {
        int a, b;
        if (j == 0 || j == ntst) {
            if (periodic && ntst > 1) { a = ntst - 1; b = 0; }
            else { jump[j] = -1.0; continue; }
        } else { a = j - 1; b = j; }
        const double dist = 0.5 * ((tm[a + 1] - tm[a]) + (tm[b + 1] - tm[b]));
        double mx = 0.0;
        for (int cc = 0; cc < n; cc++) {
            const double d = fabs(D[(size_t)b * n + cc] - D[(size_t)a * n + cc]);
            if (d > mx) mx = d;
        }
        jump[j] = (dist > 0.0) ? mx / dist : 0.0;
    }
    /* boundaries of non-periodic solutions copy their neighbour */
    if (jump[0] < 0.0) jump[0] = (ntst > 1) ? jump[1] : 0.0;
    if (jump[ntst] < 0.0) jump[ntst] = (ntst > 1) ? jump[ntst - 1] : 0.0;
    double rmax = 0.0;
    for (int j = 0; j < ntst; j++) {
        rho[j] = pow(0.5 * (jump[j] + jump[j + 1]), 1.0 / (m + 1));
        if (!isfinite(rho[j])) rho[j] = 0.0;
        if (rho[j] > rmax) rmax = rho[j];
    }
    if (!(rmax > 0.0)) {
        map_mesh(ntst, tm, ntst2, tm2);
        return 1;
    }
    /* a tiny floor keeps every interval reachable by the inversion below */
    for (int j = 0; j < ntst; j++) rho[j] = fmax(rho[j], 1e-6 * rmax);
    F[0] = 0.0;
    for (int j = 0; j < ntst; j++) F[j + 1] = F[j] + rho[j] * (tm[j + 1] - tm[j]);
    const double total = F[ntst];
    tm2[0] = tm[0];
    tm2[ntst2] = tm[ntst];
    int i = 0;
    for (int k = 1; k < ntst2; k++) {
        const double target = total * k / ntst2;
        while (i < ntst - 1 && F[i + 1] <= target) i++;
        double tnew = tm[i] + (target - F[i]) / rho[i];
        if (tnew > tm[i + 1]) tnew = tm[i + 1];
        if (tnew < tm[i]) tnew = tm[i];
        tm2[k] = tnew;
    }
    /* never produce an empty interval */
    for (int k = 1; k <= ntst2; k++)
        if (!(tm2[k] > tm2[k - 1])) {
            map_mesh(ntst, tm, ntst2, tm2);
            return 1;
        }
    return 0;
}
