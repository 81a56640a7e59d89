/*
 * cont_cycbp.c -- IPS = 2, ISW = 2 at a branch point of cycles (TY 6) in a symmetric
 * (non-generic) problem: the curve of BPs of cycles in two parameters, continued from a
 * point of such a curve (the stock AUTO-07p's starting-data EP, TY 69, or any point of a
 * curve, TY 6x), after the starting data at the BP itself (stage 1, cont_cycloci.c: w by
 * inverse iteration on the w rows, then the straight branch (u, s w, s k) growing the norm).
 *
 * Derivation.  The periodic BVP in (u, T, p1),
 *     u' - T f(u, p) = 0,   u(0) - u(1) = 0,   int <u - u_old, u_old'> = 0,
 * has at a BP of cycles a two-dimensional null space in (du, dT, dp1), so its (square
 * once bordered) Jacobian L has a one-dimensional left null space.  Pairing with a
 * multiplier (w(t), w_b, k) and integrating int <w, du'> by parts gives the adjoint
 * problem
 *     w' = -T f_u^T w + k f,   w(0) = w(1) (= w_b),
 *     int <w, f> = 0 (the dT column),   int <w, f_p1> = 0 (the dp1 column)
 * (the phase direction u_old' is T f(u_old); we use f(u), the same at the solution up
 * to the step, and T k for AUTO's scaling of k).  In a symmetric problem the second
 * parameter p2 does not unfold the BP (f_p2 stays in the symmetric subspace, w is
 * antisymmetric), so the u rows would stay singular along the curve; an unfolding
 * parameter beta in the direction of w makes the system regular (<w, w> != 0) and is 0
 * at every solution:
 *     u' = T f(u, p) - beta w,   w' = T (-f_u^T w + k f),   u, w periodic,
 *     int <u - u_old, u_old'> = 0,  int <w, f_p1> = 0,  int <w, f> = 0,
 *     int <w, w> + k^2 = N   (N fixed: the scale of w),
 * plus the arclength row.  Unknowns: U = (u, w) (NDIM 2n), and the five free scalars
 * ICP(1), T = PAR(11), ICP(2), beta, k -- AUTO-07p's layout of this curve: k =
 * PAR(NPAR+1), N = PAR(NPAR+2), beta = PAR(NPAR+3) after the user's NPAR, NINT 4.  The
 * second derivatives (f_uu^T w, f_up) are central differences of the user's f_u and f;
 * the w and scalar derivatives are exact (the system is linear in them).
 *
 * ISW = 3, a generic problem: there p2 alone cannot keep the BP (it is codimension 2), a
 * third parameter p3 takes beta's place (beta = 0 fixed: u' = T f exactly), and the free
 * scalars are ICP(1), T, ICP(2), ICP(3), k (AUTO-07p's: NINT 4, k = PAR(NPAR+1), N =
 * PAR(NPAR+2)).  The system is regular when f_p3 is not orthogonal to w (p3 unfolds the BP).
 */
#include "cycle_bif.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* B->nu, B->stage are set; the slots and free parameters of the curve */
int bvp_cbp_setup(bvp *B, int ip2)
{
    abk_work *w = B->w;
    const abk_settings *s = B->s;
    const int generic = s->isw == 3;
    int ip3 = -1;
    for (int i = 1; generic && i < s->nicp; i++)
        if (s->icp[i] != 11 && s->icp[i] != s->icp[0] && s->icp[i] - 1 != ip2) { ip3 = s->icp[i] - 1; break; }
    if (ip2 < 0 || (generic && ip3 < 0))
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = %d with IPS = 2 needs %s problem parameters in ICP "
                        "(e.g. ICP = [1, 2%s]); the period PAR(11) is added", s->isw,
                        generic ? "three" : "two", generic ? ", 3" : "");
    /* ISW = 2: k, N, beta after the user's NPAR; ISW = 3: k, N (no beta: the third
     * parameter unfolds the BP) */
    const int base = s->npar - (generic ? 2 : 3);
    if (base < 11 || s->npar > B->npa)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = %d with IPS = 2: NPAR = %d leaves no room for the "
                        "curve's internal parameters", s->isw, s->npar);
    B->ip_th = base;                        /* k */
    B->ip_nrm = base + 1;                   /* N */
    B->ip_ang = generic ? -1 : base + 2;    /* beta */
    for (int i = 0; i < 2; i++) {
        const int ip = i ? ip3 : ip2;
        if (ip >= 0 && (ip == B->ip_th || ip == B->ip_nrm || ip == B->ip_ang))
            return abk_fail(w, ABK_ERR_SETTINGS, "ISW = %d with IPS = 2: PAR(%d) holds an auxiliary "
                            "quantity of the curve; choose another ICP entry", s->isw, ip + 1);
    }
    B->n = 2 * B->nu;
    B->isp = 0;   /* the u block is coupled to w through beta: no multipliers of u alone */
    /* stage 1 frees the norm in place of ICP(2): (u, s w, s k) is a straight line in N, and
     * its direction (in the record) is then no direction of the curve, which restarts
     * with ICP(1) fixed */
    int nf = 0;
    B->ifree[nf++] = s->icp[0] - 1;
    B->ifree[nf++] = 10;
    if (B->stage == 1) B->ifree[nf++] = B->ip_nrm;
    else {
        B->ifree[nf++] = ip2;
        if (generic) B->ifree[nf++] = ip3;
    }
    if (!generic) B->ifree[nf++] = B->ip_ang;
    B->ifree[nf++] = B->ip_th;
    B->np = B->rhs_np = nf;
    const size_t nu = (size_t)B->nu, npa = (size_t)B->npa;
    /* f, fu, g+, g-, U shifted, par shifted, f+, f- */
    B->cyw = calloc(nu + nu * nu + 4 * nu + 2 * nu + npa + 2 * nu, sizeof(double));
    if (!B->cyw) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the locus of cycles");
    return ABK_OK;
}

/* g = (T f - beta w, T (-f_u^T w + k f)); f and f_u left in f, fu */
static int g_eval(bvp *B, const double *U, const double *par, double *g, double *f, double *fu)
{
    const int nu = B->nu;
    int rc = abk_call_func_cols(B->w, U, par, 1, f, fu, NULL, 0, NULL);
    if (rc != ABK_OK) return rc;
    const double T = par[10], be = B->ip_ang >= 0 ? par[B->ip_ang] : 0.0, k = par[B->ip_th];
    const double *wv = U + nu;
    for (int r = 0; r < nu; r++) {
        double a = 0.0;
        for (int c = 0; c < nu; c++) a += fu[c + (size_t)r * nu] * wv[c];
        g[r] = T * f[r] - be * wv[r];
        g[nu + r] = T * (-a + k * f[r]);
    }
    return 0;
}

/* h = <w, f(u)> at one point (f into fb) */
static int h_eval(bvp *B, const double *U, const double *par, const double *wv, double *fb, double *h)
{
    int rc = abk_call_func_cols(B->w, U, par, 0, fb, NULL, NULL, 0, NULL);
    if (rc != ABK_OK) return rc;
    double a = 0.0;
    for (int r = 0; r < B->nu; r++) a += wv[r] * fb[r];
    *h = a;
    return 0;
}

int bvp_cbp_rhs(bvp *B, const double *U, double *g, double *dgdu, double *dgdp)
{
    const int nu = B->nu, n = B->n, npa = B->npa;
    const double *par = B->cur_par;
    double *f = B->cyw, *fu = f + nu, *gp = fu + (size_t)nu * nu, *gm = gp + n;
    double *Us = gm + n, *ps = Us + n;
    int rc = g_eval(B, U, par, g, f, fu);
    if (rc != 0 || !dgdu) return rc;
    const double T = par[10], be = B->ip_ang >= 0 ? par[B->ip_ang] : 0.0, k = par[B->ip_th];
    const double *wv = U + nu;
    memset(dgdu, 0, sizeof(double) * (size_t)n * n);
    memset(dgdp, 0, sizeof(double) * (size_t)n * B->np);
    /* exact w columns: d g_u / dw = -beta I, d g_w / dw = -T f_u^T */
    for (int c = 0; c < nu; c++) {
        dgdu[c + (size_t)(nu + c) * n] = -be;
        for (int r = 0; r < nu; r++) dgdu[(nu + r) + (size_t)(nu + c) * n] = -T * fu[c + (size_t)r * nu];
    }
    /* exact columns of T, beta, k (saved before f, fu are overwritten) */
    for (int l = 0; l < B->np; l++) {
        const int idx = B->ifree[l];
        double *col = dgdp + (size_t)l * n;
        if (idx == 10)
            for (int r = 0; r < nu; r++) {
                double a = 0.0;
                for (int c = 0; c < nu; c++) a += fu[c + (size_t)r * nu] * wv[c];
                col[r] = f[r];
                col[nu + r] = -a + k * f[r];
            }
        else if (idx == B->ip_ang)
            for (int r = 0; r < nu; r++) col[r] = -wv[r];
        else if (idx == B->ip_th)
            for (int r = 0; r < nu; r++) col[nu + r] = T * f[r];
    }
    /* u columns: d(T f)/du = T f_u, and d(f_u^T w)/du = the Hessian of h(u) = <w, f(u)>,
     * symmetric, by second differences of h alone (2 nu^2 calls of func; differencing
     * g, whose f_u is itself a difference, took 2 nu (2 nu + 1) and was less accurate:
     * its rounding error is eps / (1e-5 * 1e-7), this one's eps / delta^2) */
    double umax = 0.0;
    for (int c = 0; c < nu; c++) umax = fmax(umax, fabs(U[c]));
    for (int c = 0; c < nu; c++)
        for (int r = 0; r < nu; r++) {
            const double fr = fu[r + (size_t)c * nu];
            dgdu[r + (size_t)c * n] = T * fr;
            dgdu[(nu + r) + (size_t)c * n] = T * k * fr;
        }
    double h0 = 0.0;
    for (int r = 0; r < nu; r++) h0 += wv[r] * f[r];
    const double d = 1e-4 * (1.0 + umax);
    memcpy(Us, U, sizeof(double) * n);
    for (int c = 0; c < nu; c++) {
        double hp, hm;
        Us[c] = U[c] + d;
        if ((rc = h_eval(B, Us, par, wv, gp, &hp)) != 0) return rc;
        Us[c] = U[c] - d;
        if ((rc = h_eval(B, Us, par, wv, gp, &hm)) != 0) return rc;
        Us[c] = U[c];
        dgdu[(nu + c) + (size_t)c * n] -= T * (hp - 2.0 * h0 + hm) / (d * d);
        for (int r = 0; r < c; r++) {
            double hpp, hpm, hmp, hmm;
            Us[r] = U[r] + d; Us[c] = U[c] + d;
            if ((rc = h_eval(B, Us, par, wv, gp, &hpp)) != 0) return rc;
            Us[c] = U[c] - d;
            if ((rc = h_eval(B, Us, par, wv, gp, &hpm)) != 0) return rc;
            Us[r] = U[r] - d;
            if ((rc = h_eval(B, Us, par, wv, gp, &hmm)) != 0) return rc;
            Us[c] = U[c] + d;
            if ((rc = h_eval(B, Us, par, wv, gp, &hmp)) != 0) return rc;
            Us[r] = U[r]; Us[c] = U[c];
            const double hrc = T * (hpp - hpm - hmp + hmm) / (4.0 * d * d);
            dgdu[(nu + r) + (size_t)c * n] -= hrc;
            dgdu[(nu + c) + (size_t)r * n] -= hrc;
        }
    }
    /* the problem parameters: central differences of g (f_p, f_up^T w) */
    memcpy(ps, par, sizeof(double) * npa);
    for (int l = 0; l < B->np; l++) {
        const int idx = B->ifree[l];
        if (idx == 10 || idx == B->ip_ang || idx == B->ip_th || idx == B->ip_nrm) continue;
        const double e = 1e-5 * (1.0 + fabs(par[idx]));
        ps[idx] = par[idx] + e;
        if ((rc = g_eval(B, U, ps, gp, f, fu)) != 0) return rc;
        ps[idx] = par[idx] - e;
        if ((rc = g_eval(B, U, ps, gm, f, fu)) != 0) return rc;
        ps[idx] = par[idx];
        double *col = dgdp + (size_t)l * n;
        for (int r = 0; r < n; r++) col[r] = (gp[r] - gm[r]) / (2.0 * e);
    }
    return 0;
}

/* phi1 = <w, f_p1(u)>, phi2 = <w, f(u)> at one point U (f_p1 by central differences) */
static int phis(bvp *B, const double *U, double *par, double *phi)
{
    const int nu = B->nu, p1 = B->ifree[0];
    double *f = B->cyw, *fu = f + nu;
    double *fa = fu + (size_t)nu * nu + 4 * nu + 2 * nu + B->npa, *fb = fa + nu;
    const double *wv = U + nu, p = par[p1], e = 1e-6 * (1.0 + fabs(p));
    int rc = abk_call_func_cols(B->w, U, par, 0, f, fu, NULL, 0, NULL);
    if (rc != ABK_OK) return rc;
    par[p1] = p + e;
    rc = abk_call_func_cols(B->w, U, par, 0, fa, fu, NULL, 0, NULL);
    par[p1] = p - e;
    if (rc == ABK_OK) rc = abk_call_func_cols(B->w, U, par, 0, fb, fu, NULL, 0, NULL);
    par[p1] = p;
    if (rc != ABK_OK) return rc;
    phi[0] = phi[1] = 0.0;
    for (int r = 0; r < nu; r++) {
        phi[0] += wv[r] * (fa[r] - fb[r]) / (2.0 * e);
        phi[1] += wv[r] * f[r];
    }
    return 0;
}

int bvp_cbp_rows(bvp *B, const double *u, const double *par, const double *ph_u,
                 const double *ph_up, const arc_t *arc, int jac)
{
    const int n = B->n, nu = B->nu, np = B->np, ntpl = B->ntpl, nx = B->nx, N = B->N, m = B->m;
    const double *u1 = u + (size_t)N * m * n;
    abk_bsys *S = B->S;
    for (int c = 0; c < n; c++) B->rbc[c] = u[c] - u1[c];
    double *row = jac ? S->brd : NULL;
    if (row) memset(row, 0, sizeof(double) * (size_t)np * nx);
    double *ps = malloc(sizeof(double) * (size_t)B->npa), *Us = malloc(sizeof(double) * (size_t)n);
    double *wcol = malloc(sizeof(double) * 2 * (size_t)nu);
    if (!ps || !Us || !wcol) {
        free(ps); free(Us); free(wcol);
        return abk_fail(B->w, ABK_ERR_NOMEM, "out of memory");
    }
    memcpy(ps, par, sizeof(double) * (size_t)B->npa);
    double ph = 0.0, I1 = 0.0, I2 = 0.0, nrm = 0.0;
    int rc = 0;
    for (int q = 0; q < ntpl && rc == 0; q++) {
        const double wq = B->wq[q];
        const double *uq = u + (size_t)q * n, *pu = ph_u + (size_t)q * n, *pd = ph_up + (size_t)q * n;
        double phi[2], pa[2], pb[2];
        if ((rc = phis(B, uq, ps, phi)) != 0) break;
        /* phi is linear in w: its w columns are f_p1 and f at uq, exactly */
        const double *fq = B->cyw, *fa = fq + (size_t)nu + (size_t)nu * nu + 6 * (size_t)nu + B->npa;
        const double e1 = 1e-6 * (1.0 + fabs(ps[B->ifree[0]]));
        for (int c = 0; c < nu; c++) {
            wcol[c] = (fa[c] - fa[nu + c]) / (2.0 * e1);
            wcol[nu + c] = fq[c];
        }
        I1 += wq * phi[0];
        I2 += wq * phi[1];
        for (int c = 0; c < nu; c++) {
            ph += wq * (uq[c] - pu[c]) * pd[c];
            nrm += wq * uq[nu + c] * uq[nu + c];
        }
        if (!row) continue;
        double *r0 = row, *r1 = row + nx, *r2 = row + 2 * (size_t)nx, *r3 = row + 3 * (size_t)nx;
        memcpy(Us, uq, sizeof(double) * n);
        for (int c = 0; c < nu; c++) {
            r1[q * n + nu + c] = wq * wcol[c];
            r2[q * n + nu + c] = wq * wcol[nu + c];
        }
        /* the u columns by central differences */
        for (int c = 0; c < nu && rc == 0; c++) {
            const double e = 1e-5 * (1.0 + fabs(uq[c]));
            Us[c] = uq[c] + e;
            if ((rc = phis(B, Us, ps, pa)) != 0) break;
            Us[c] = uq[c] - e;
            if ((rc = phis(B, Us, ps, pb)) != 0) break;
            Us[c] = uq[c];
            r1[q * n + c] = wq * (pa[0] - pb[0]) / (2.0 * e);
            r2[q * n + c] = wq * (pa[1] - pb[1]) / (2.0 * e);
        }
        for (int c = 0; c < nu; c++) {
            r0[q * n + c] = wq * pd[c];
            r3[q * n + nu + c] = 2.0 * wq * uq[nu + c];
        }
        for (int l = 0; l < np && rc == 0; l++) {
            const int idx = B->ifree[l];
            /* not in phi (nor is the period: f, f_p1 and w are all per unit time) */
            if (idx == 10 || idx == B->ip_ang || idx == B->ip_th || idx == B->ip_nrm) continue;
            const double p = par[idx], e = 1e-4 * (1.0 + fabs(p));
            ps[idx] = p + e;
            if ((rc = phis(B, uq, ps, pa)) != 0) break;
            ps[idx] = p - e;
            if ((rc = phis(B, uq, ps, pb)) != 0) break;
            ps[idx] = p;
            r1[ntpl * n + l] += wq * (pa[0] - pb[0]) / (2.0 * e);
            r2[ntpl * n + l] += wq * (pa[1] - pb[1]) / (2.0 * e);
        }
    }
    free(ps); free(Us); free(wcol);
    if (rc != 0) return rc;
    const double k = par[B->ip_th];
    B->rb[0] = ph;
    B->rb[1] = I1;
    B->rb[2] = I2;
    B->rb[3] = nrm + k * k - par[B->ip_nrm];
    if (row) {
        const int lk = bvp_slot(B, B->ip_th), ln = bvp_slot(B, B->ip_nrm);
        if (lk >= 0) row[3 * (size_t)nx + ntpl * n + lk] = 2.0 * k;
        if (ln >= 0) row[3 * (size_t)nx + ntpl * n + ln] = -1.0;
    }
    B->rb[np - 1] = bvp_arclength(B, u, par, arc);
    if (!jac) return 0;
    bvp_arclength_row(B, arc, S->brd + (size_t)(np - 1) * nx);
    bvp_periodic_bc(B);
    return 0;
}

/* A restart record wider than (u, w) (the stock AUTO-07p's 4n starting data): its first
 * 2n columns, in buffers the caller frees.  Returns 1 when *out was filled. */
int bvp_cbp_narrow(bvp *B, const abk_solution *st, abk_solution *out, double **ubuf, double **dbuf)
{
    const int n = B->n;
    *ubuf = *dbuf = NULL;
    if (B->lk != ABK_TY_BPC || st->ndim <= n) return 0;
    *out = *st;
    *ubuf = malloc(sizeof(double) * (size_t)st->ntpl * n);
    if (!*ubuf) return -1;
    for (int q = 0; q < st->ntpl; q++)
        memcpy(*ubuf + (size_t)q * n, st->u + (size_t)q * st->ndim, sizeof(double) * n);
    out->u = *ubuf;
    out->ndim = n;
    out->udot = NULL;   /* the starting data's direction is not one of this curve */
    out->nfpr = 0;
    return 1;
}
