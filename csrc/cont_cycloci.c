/*
 * cont_cycloci.c -- IPS = 2, ISW = 2: two-parameter curves of folds (LPC),
 * period doublings (PD) and tori (TR) of cycles, as extended periodic BVPs
 * (Doedel, Govaerts & Kuznetsov, SIAM J. Numer. Anal. 41 (2003); the AUTO-07p
 * manual, sec. 10.7.5 and 10.7.9).  With U = (u, v) (TR: (u, vr, vi)) on t in [0, 1]:
 *   u' = T f(u, p)                                   u(1) = u(0)
 *   LPC  v' = T f_u v + theta f,  v(1) = v(0),  int <v, u_old'> = 0,
 *        int <v, v> + theta^2 = N
 *   PD   v' = T f_u v,            v(1) = -v(0), int <v, v> = N
 *   TR   vr' = T f_u vr, vi' = T f_u vi,  vr(1) + i vi(1) = e^{i phi} (vr(0) + i vi(0)),
 *        int <vr, vr> + <vi, vi> = N,  int <vr, vi_ref> - <vi, vr_ref> = 0
 * plus the phase condition of u and the pseudo-arclength row.  As AUTO-07p,
 * the auxiliary unknowns live in PAR slots after the user's NPAR: theta PAR(NPAR+1) and
 * N PAR(NPAR+2) (LPC), N PAR(NPAR+1) (PD, TR); phi is PAR(12) (TR).  A restart at a labelled LPC / PD / TR
 * of a periodic branch (an s. record of the user's NDIM) first generates the
 * starting data (stage 1, written with ISW = -2): the null function (v, theta)
 * of the linearised problem at fixed u, p is found by inverse iteration and the
 * branch (u, s v, s theta) with N = s^2 |v|^2 free, which is a straight line,
 * is stepped along for NMX points, ending in an EP of the locus type.  A
 * restart at a point of that output (NDIM = 2n or 3n) continues the curve
 * (stage 2) with N fixed and ICP(1), ICP(2), the period and theta (LPC) or
 * phi (TR) free.  The extended Jacobian needs f_uu v and f_up v: central
 * differences of the user's f_u and f_p along v.
 */
#include "cycle_bif.h"
#include "mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int nblocks(int lk) { return lk == ABK_TY_TR ? 2 : 1; }   /* v blocks */

int bvp_cyl_setup(bvp *B)
{
    abk_work *w = B->w;
    const abk_settings *s = B->s;
    const abk_solution *st = w->start;
    B->ip_th = B->ip_nrm = B->ip_ang = -1;
    if (!st || st->ntpl <= 1)
        return abk_fail(w, ABK_ERR_START, "ISW = %d with IPS = 2 restarts at a labelled LP, PD, TR or BP "
                        "of a periodic branch (IRS), or at a point of such a curve", s->isw);
    const int t = s->start_type ? s->start_type : st->itp;
    const int at = t < 0 ? -t : t;
    const int kind = at >= 10 ? at / 10 : at % 10;
    if (s->isw == 3 && kind != ABK_TY_BPC)
        return abk_fail(w, ABK_ERR_UNSUPPORTED, "ISW = 3 with IPS = 2 is not supported at label %d (TY %d): "
                        "it continues branch points of cycles in three parameters; LP / PD / TR curves "
                        "of cycles are ISW = 2", st->lab, t);
    if (kind == ABK_TY_BPC) {
        /* a symmetric BP of cycles: (u, w) with an adjoint null function (cont_cycbp.c) */
        B->lk = kind;
        B->nu = s->ndim;
        if (st->ndim == B->nu) B->stage = 1;
        else if (st->ndim == 2 * B->nu || st->ndim == 4 * B->nu) B->stage = 2;
        else
            return abk_fail(w, ABK_ERR_START, "ISW = 2: the restart record (label %d) has %d components; "
                            "NDIM = %d needs %d (a periodic orbit), %d or %d (a point of a BP curve)",
                            st->lab, st->ndim, B->nu, B->nu, 2 * B->nu, 4 * B->nu);
        int q2 = -1;
        for (int i = 1; i < s->nicp; i++)
            if (s->icp[i] != 11 && s->icp[i] != s->icp[0]) { q2 = s->icp[i] - 1; break; }
        if (s->icp[0] == 11)
            return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 with IPS = 2: ICP(1) must be a problem parameter, "
                            "not the period PAR(11)");
        return bvp_cbp_setup(B, q2);
    }
    if (kind != ABK_TY_LPC && kind != ABK_TY_PD && kind != ABK_TY_TR)
        return abk_fail(w, ABK_ERR_START, "ISW = 2 with IPS = 2: label %d is of type %d, not a fold (LP), "
                        "period doubling (PD) or torus (TR) of cycles or a point of such a curve",
                        st->lab, t);
    B->lk = kind;
    B->nu = s->ndim;
    const int k = 1 + nblocks(kind);
    if (st->ndim == B->nu) B->stage = 1;
    else if (st->ndim == k * B->nu) B->stage = 2;
    else
        return abk_fail(w, ABK_ERR_START, "ISW = 2: the restart record (label %d) has %d components; "
                        "NDIM = %d needs %d (a periodic orbit) or %d (a point of the curve)",
                        st->lab, st->ndim, B->nu, B->nu, k * B->nu);
    B->n = k * B->nu;
    B->isp = B->stage == 2 && s->isp != 0;   /* ISP only decides whether multipliers are computed */
    /* the second problem parameter: the first ICP entry after ICP(1) that is not the period */
    int ip2 = -1;
    for (int i = 1; i < s->nicp; i++)
        if (s->icp[i] != 11 && s->icp[i] != s->icp[0]) { ip2 = s->icp[i] - 1; break; }
    if (B->stage == 2 && ip2 < 0)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 with IPS = 2 needs two problem parameters in ICP "
                        "(e.g. ICP = [1, 2]); the period PAR(11) is added");
    const int p1 = s->icp[0] - 1;
    if (p1 == 10)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 with IPS = 2: ICP(1) must be a problem parameter, "
                        "not the period PAR(11)");
    /* AUTO-07p's internal parameters follow the user's NPAR, which the caller passes
     * grown by them (2 for LPC: theta, then the norm; 1 for PD / TR: the norm) */
    const int base = s->npar - (kind == ABK_TY_LPC ? 2 : 1);
    if (base < 11 || s->npar > B->npa)
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 with IPS = 2: NPAR = %d leaves no room for the "
                        "curve's internal parameters", s->npar);
    /* AUTO-07p's orders of the active parameters */
    int nf = 0;
    B->ifree[nf++] = p1;
    if (kind == ABK_TY_LPC) {
        B->ip_th = base;
        B->ip_nrm = base + 1;
        B->ifree[nf++] = 10;
        B->ifree[nf++] = B->stage == 1 ? B->ip_nrm : ip2;
        B->ifree[nf++] = B->ip_th;
    } else if (kind == ABK_TY_PD) {
        B->ip_nrm = base;
        if (B->stage == 1) { B->ifree[nf++] = 10; B->ifree[nf++] = B->ip_nrm; }
        else { B->ifree[nf++] = ip2; B->ifree[nf++] = 10; }
    } else {
        B->ip_ang = 11;
        B->ip_nrm = base;
        if (B->stage == 1) { B->ifree[nf++] = 10; B->ifree[nf++] = 11; B->ifree[nf++] = B->ip_nrm; }
        else { B->ifree[nf++] = ip2; B->ifree[nf++] = 10; B->ifree[nf++] = 11; }
    }
    B->np = B->rhs_np = nf;
    if (ip2 >= 0 && (ip2 == B->ip_th || ip2 == B->ip_nrm || ip2 == B->ip_ang))
        return abk_fail(w, ABK_ERR_SETTINGS, "ISW = 2 with IPS = 2: PAR(%d) holds an auxiliary quantity "
                        "of the curve; choose another ICP(2)", ip2 + 1);
    const size_t nu = (size_t)B->nu, npa = (size_t)B->npa;
    /* f, fu, fp; fu at u +- e v, fp at u +- e v; f_uu v, f_up v; the shifted u */
    B->cyw = calloc(nu + 5 * nu * nu + 5 * nu * npa + nu, sizeof(double));
    if (!B->cyw) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the locus of cycles");
    return ABK_OK;
}

/* g = (T f, T f_u v + theta f [, T f_u vi]) with its derivatives (extended rhs) */
int bvp_cyl_rhs(bvp *B, const double *U, double *g, double *dgdu, double *dgdp)
{
    if (B->lk == ABK_TY_BPC) return bvp_cbp_rhs(B, U, g, dgdu, dgdp);
    const int nu = B->nu, n = B->n, nb = nblocks(B->lk), npa = B->npa;
    const double *par = B->cur_par;
    const double T = par[10], th = B->lk == ABK_TY_LPC ? par[B->ip_th] : 0.0;
    const size_t s2 = (size_t)nu * nu, sp = (size_t)nu * npa;
    double *f = B->cyw, *fu = f + nu, *fp = fu + s2;
    double *fua = fp + sp, *fub = fua + s2, *fpa = fub + s2, *fpb = fpa + sp;
    double *D = fpb + sp, *Dp = D + s2, *us = Dp + sp;
    const int want_p = dgdu != NULL && B->nfdc > 0;
    int rc = abk_call_func_cols(B->w, U, par, want_p ? 2 : 1, f, fu, want_p ? fp : NULL, B->nfdc,
                                B->fdcols);
    if (rc != ABK_OK) return rc;
    for (int r = 0; r < nu; r++) g[r] = T * f[r];
    for (int b = 0; b < nb; b++) {
        const double *v = U + (size_t)(b + 1) * nu;
        for (int r = 0; r < nu; r++) {
            double a = 0.0;
            for (int c = 0; c < nu; c++) a += fu[r + (size_t)c * nu] * v[c];
            g[(b + 1) * nu + r] = T * a + th * f[r];
        }
    }
    if (!dgdu) return 0;
    memset(dgdu, 0, sizeof(double) * (size_t)n * n);
    memset(dgdp, 0, sizeof(double) * (size_t)n * B->np);
    for (int c = 0; c < nu; c++)
        for (int r = 0; r < nu; r++)
            for (int b = 0; b <= nb; b++)
                dgdu[(b * nu + r) + (size_t)(b * nu + c) * n] = T * fu[r + (size_t)c * nu];
    for (int b = 0; b < nb; b++) {
        const double *v = U + (size_t)(b + 1) * nu;
        double vmax = 0.0, umax = 0.0;
        for (int c = 0; c < nu; c++) { vmax = fmax(vmax, fabs(v[c])); umax = fmax(umax, fabs(U[c])); }
        memset(D, 0, sizeof(double) * s2);
        memset(Dp, 0, sizeof(double) * sp);
        if (vmax > 0.0) {
            /* f_uu v = d/de f_u(u + e v) and f_up v = d/de f_p(u + e v): central differences */
            const double e = 1e-5 * (1.0 + umax) / vmax;
            for (int c = 0; c < nu; c++) us[c] = U[c] + e * v[c];
            rc = abk_call_func_cols(B->w, us, par, want_p ? 2 : 1, B->f, fua, want_p ? fpa : NULL,
                                    B->nfdc, B->fdcols);
            if (rc != ABK_OK) return rc;
            for (int c = 0; c < nu; c++) us[c] = U[c] - e * v[c];
            rc = abk_call_func_cols(B->w, us, par, want_p ? 2 : 1, B->f, fub, want_p ? fpb : NULL,
                                    B->nfdc, B->fdcols);
            if (rc != ABK_OK) return rc;
            for (size_t k = 0; k < s2; k++) D[k] = (fua[k] - fub[k]) / (2.0 * e);
            if (want_p)
                for (int i = 0; i < B->nfdc; i++)
                    for (int r = 0; r < nu; r++) {
                        const size_t k = r + (size_t)B->fdcols[i] * nu;
                        Dp[k] = (fpa[k] - fpb[k]) / (2.0 * e);
                    }
        }
        const int o = (b + 1) * nu;
        for (int c = 0; c < nu; c++)
            for (int r = 0; r < nu; r++)
                dgdu[(o + r) + (size_t)c * n] = T * D[r + (size_t)c * nu] + th * fu[r + (size_t)c * nu];
        for (int l = 0; l < B->np; l++) {
            const int idx = B->ifree[l];
            double *col = dgdp + (size_t)l * n;
            if (idx == 10) {
                for (int r = 0; r < nu; r++) {
                    if (b == 0) col[r] = f[r];
                    double a = 0.0;
                    for (int c = 0; c < nu; c++) a += fu[r + (size_t)c * nu] * v[c];
                    col[o + r] = a;
                }
            } else if (idx == B->ip_th) {
                for (int r = 0; r < nu; r++) col[o + r] = f[r];
            } else if (idx != B->ip_nrm && idx != B->ip_ang) {
                for (int r = 0; r < nu; r++) {
                    if (b == 0) col[r] = T * fp[r + (size_t)idx * nu];
                    col[o + r] = T * Dp[r + (size_t)idx * nu] + th * fp[r + (size_t)idx * nu];
                }
            }
        }
    }
    return 0;
}

/* Boundary conditions, integral conditions and the arclength row of the
 * extended system (the collocation blocks are bvp_build's). */
int bvp_cyl_rows(bvp *B, const double *u, const double *par, const double *ph_u,
                 const double *ph_up, const arc_t *arc, int jac)
{
    if (B->lk == ABK_TY_BPC) return bvp_cbp_rows(B, u, par, ph_u, ph_up, arc, jac);
    const int n = B->n, nu = B->nu, np = B->np, ntpl = B->ntpl, nx = B->nx, N = B->N, m = B->m;
    const double *u1 = u + (size_t)N * m * n;
    abk_bsys *S = B->S;
    const int lk = B->lk;
    const double phi = lk == ABK_TY_TR ? par[B->ip_ang] : 0.0, cp = cos(phi), sp = sin(phi);
    for (int c = 0; c < nu; c++) B->rbc[c] = u[c] - u1[c];
    if (lk == ABK_TY_LPC)
        for (int c = nu; c < n; c++) B->rbc[c] = u[c] - u1[c];
    else if (lk == ABK_TY_PD)
        for (int c = nu; c < n; c++) B->rbc[c] = u[c] + u1[c];
    else
        for (int c = 0; c < nu; c++) {
            const double r0 = u[nu + c], i0 = u[2 * nu + c];
            B->rbc[nu + c] = cp * r0 - sp * i0 - u1[nu + c];
            B->rbc[2 * nu + c] = sp * r0 + cp * i0 - u1[2 * nu + c];
        }
    /* border rows: 0 phase of u, then the locus rows, last the arclength */
    double *row = jac ? S->brd : NULL;
    if (row) memset(row, 0, sizeof(double) * (size_t)np * nx);
    double ph = 0.0, a1 = 0.0, a2 = 0.0;
    const int lth = B->ip_th >= 0 ? bvp_slot(B, B->ip_th) : -1, lnr = bvp_slot(B, B->ip_nrm);
    for (int q = 0; q < ntpl; q++) {
        const double wq = B->wq[q];
        const double *uq = u + (size_t)q * n, *pu = ph_u + (size_t)q * n, *pd = ph_up + (size_t)q * n;
        for (int c = 0; c < nu; c++) {
            ph += wq * (uq[c] - pu[c]) * pd[c];
            if (row) row[q * n + c] = wq * pd[c];
        }
        if (lk == ABK_TY_LPC) {
            for (int c = 0; c < nu; c++) {
                a1 += wq * uq[nu + c] * pd[c];           /* int <v, u_old'> */
                a2 += wq * uq[nu + c] * uq[nu + c];      /* int <v, v> */
                if (row) {
                    row[nx + q * n + nu + c] = wq * pd[c];
                    row[2 * nx + q * n + nu + c] = 2.0 * wq * uq[nu + c];
                }
            }
        } else if (lk == ABK_TY_PD) {
            for (int c = nu; c < n; c++) {
                a1 += wq * uq[c] * uq[c];
                if (row) row[nx + q * n + c] = 2.0 * wq * uq[c];
            }
        } else {
            for (int c = 0; c < nu; c++) {
                const double vr = uq[nu + c], vi = uq[2 * nu + c];
                const double rr = pu[nu + c], ri = pu[2 * nu + c];
                a1 += wq * (vr * vr + vi * vi);
                a2 += wq * (vr * ri - vi * rr);
                if (row) {
                    row[nx + q * n + nu + c] = 2.0 * wq * vr;
                    row[nx + q * n + 2 * nu + c] = 2.0 * wq * vi;
                    row[2 * nx + q * n + nu + c] = wq * ri;
                    row[2 * nx + q * n + 2 * nu + c] = -wq * rr;
                }
            }
        }
    }
    const double Nv = par[B->ip_nrm];
    B->rb[0] = ph;
    if (lk == ABK_TY_LPC) {
        const double th = par[B->ip_th];
        B->rb[1] = a1;
        B->rb[2] = a2 + th * th - Nv;
        if (row) {
            if (lth >= 0) row[2 * nx + ntpl * n + lth] = 2.0 * th;
            if (lnr >= 0) row[2 * nx + ntpl * n + lnr] = -1.0;
        }
    } else if (lk == ABK_TY_PD) {
        B->rb[1] = a1 - Nv;
        if (row && lnr >= 0) row[nx + ntpl * n + lnr] = -1.0;
    } else {
        B->rb[1] = a1 - Nv;
        B->rb[2] = a2;
        if (row && lnr >= 0) row[nx + ntpl * n + lnr] = -1.0;
    }
    B->rb[np - 1] = bvp_arclength(B, u, par, arc);
    if (!jac) return 0;
    bvp_arclength_row(B, arc, S->brd + (size_t)(np - 1) * nx);
    bvp_periodic_bc(B);
    if (lk == ABK_TY_PD)   /* v(1) = -v(0) */
        for (int c = nu; c < n; c++) S->bcb[c + c * n] = 1.0;
    if (lk == ABK_TY_TR) {
        const int la = bvp_slot(B, B->ip_ang);
        for (int c = 0; c < nu; c++) {
            const int r = nu + c, i = 2 * nu + c;
            S->bca[r + r * n] = cp;
            S->bca[r + i * n] = -sp;
            S->bca[i + r * n] = sp;
            S->bca[i + i * n] = cp;
            if (la >= 0) {
                S->bcp[r + la * n] = -sp * u[r] - cp * u[i];
                S->bcp[i + la * n] = cp * u[r] - sp * u[i];
            }
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- stage 1 */

/* The null function of the linearised problem at (u, p) in B->cur (v = 0):
 * v' - T f_u v [- theta f] = 0 with the locus's boundary map [and
 * int <v, u'> = 0], by inverse iteration on the v rows of the extended
 * collocation Jacobian.  Result: B->cur.tau (unit, weighted), v and theta. */
static int null_function(bvp *B)
{
    abk_work *w = B->w;
    bvp_pt *X = &B->cur;
    const int n = B->n, nu = B->nu, m = B->m, N = B->N, ntpl = B->ntpl, lk = B->lk;
    /* BPC (cont_cycbp.c): the w rows are the adjoint problem, k the bordering column and
     * int <w, f> = 0 the bordering row, as theta and int <v, u_old'> of LPC */
    const int nv = n - nu, np1 = lk == ABK_TY_LPC || lk == ABK_TY_BPC ? 1 : 0;
    int rc = bvp_eval_upold(B, X);
    if (rc != 0) return rc;
    memset(X->tau, 0, sizeof(double) * B->nx);
    arc_t arc = {X->u, X->par, X->tau, 0.0, ARC_STEP, 0};
    rc = bvp_build(B, X->u, X->par, X->u, X->upold, &arc, 1);
    if (rc != 0) return rc;
    abk_bsys *S1 = abk_bsys_new(nv, m, N, np1);
    const size_t nr1 = (size_t)m * nv, nx1 = (size_t)ntpl * nv + np1;
    double *rc1 = calloc((size_t)N * nr1, sizeof(double));
    double *x = calloc(nx1, sizeof(double)), *rbc = calloc((size_t)nv, sizeof(double));
    double rb = 0.0;
    if (!S1 || !rc1 || !x || !rbc) { rc = abk_fail(w, ABK_ERR_NOMEM, "out of memory"); goto done; }
    const abk_bsys *S = B->S;
    const int lth = np1 ? bvp_slot(B, B->ip_th) : -1;
    for (int j = 0; j < N; j++) {
        const double *bj = S->blk + (size_t)j * S->nr * S->nc;
        double *b1 = S1->blk + (size_t)j * nr1 * S1->nc;
        for (int i = 0; i < m; i++)
            for (int r = 0; r < nv; r++) {
                const size_t row = (size_t)i * n + nu + r, row1 = (size_t)i * nv + r;
                for (int k = 0; k <= m; k++)
                    for (int c = 0; c < nv; c++)
                        b1[row1 + ((size_t)k * nv + c) * nr1] = bj[row + ((size_t)k * n + nu + c) * S->nr];
                if (lth >= 0) b1[row1 + (size_t)(m + 1) * nv * nr1] = bj[row + ((size_t)(m + 1) * n + lth) * S->nr];
            }
    }
    for (int c = 0; c < nv; c++) {
        S1->bca[c + c * nv] = 1.0;
        S1->bcb[c + c * nv] = lk == ABK_TY_PD ? 1.0 : -1.0;
    }
    if (lk == ABK_TY_TR) {
        const double phi = X->par[B->ip_ang], cp = cos(phi), sp = sin(phi);
        for (int c = 0; c < nu; c++) {
            S1->bca[c + c * nv] = cp;
            S1->bca[c + (nu + c) * nv] = -sp;
            S1->bca[nu + c + c * nv] = sp;
            S1->bca[nu + c + (nu + c) * nv] = cp;
        }
    }
    if (np1)
        for (int q = 0; q < ntpl; q++)
            for (int c = 0; c < nv; c++) S1->brd[q * nv + c] = B->wq[q] * X->upold[(size_t)q * n + c];
    int f = abk_bsys_factor(S1, 0);
    if (f > 0) {
        /* exactly singular (located exactly): perturb the boundary rows slightly */
        for (int c = 0; c < nv; c++) S1->bcb[c + c * nv] *= 1.0 + 1e-12;
        if (np1)
            for (int q = 0; q < ntpl; q++)
                for (int c = 0; c < nv; c++) S1->brd[q * nv + c] = B->wq[q] * X->upold[(size_t)q * n + c];
        f = abk_bsys_factor(S1, 0);
    }
    if (f != 0) { rc = abk_fail(w, ABK_ERR_START, "the null function of the %s could not be computed",
                                lk == ABK_TY_LPC ? "fold" : lk == ABK_TY_PD ? "period doubling" :
                                lk == ABK_TY_BPC ? "branch point" : "torus");
                  goto done; }
    for (size_t q = 0; q < nx1; q++) x[q] = sin(1.0 + 0.37 * (double)q);
    for (int it = 0; it < 6; it++) {
        for (int j = 0; j < N; j++) {
            const double h = B->tm[j + 1] - B->tm[j];
            for (int i = 0; i < m; i++)
                for (int c = 0; c < nv; c++) {
                    double a = 0.0;
                    for (int k = 0; k <= m; k++) a += B->col.lv[i][k] * x[(size_t)(j * m + k) * nv + c];
                    rc1[j * nr1 + (size_t)i * nv + c] = h * a;
                }
        }
        memset(rbc, 0, sizeof(double) * nv);
        if (abk_bsys_solve(S1, rc1, rbc, &rb, x) != 0) {
            rc = abk_fail(w, ABK_ERR_LAPACK, "LAPACK failure (null function of the locus)");
            goto done;
        }
        double mx = 0.0;
        for (size_t q = 0; q < nx1; q++) mx = fmax(mx, fabs(x[q]));
        if (!(mx > 0.0) || !isfinite(mx)) {
            rc = abk_fail(w, ABK_ERR_START, "the null function of the locus could not be computed");
            goto done;
        }
        for (size_t q = 0; q < nx1; q++) x[q] /= mx;
    }
    for (int q = 0; q < ntpl; q++)
        memcpy(X->tau + (size_t)q * n + nu, x + (size_t)q * nv, sizeof(double) * nv);
    if (lth >= 0) {
        /* AUTO's sign: theta (the period's share) positive */
        const double th = x[(size_t)ntpl * nv];
        const double sg = th < 0 ? -1.0 : 1.0;
        for (int i = 0; i < B->nx; i++) X->tau[i] *= sg;
        X->tau[(size_t)ntpl * n + lth] = fabs(th);
    }
    if (bvp_wnormalize(B, X->tau) != 0) rc = abk_fail(w, ABK_ERR_START, "degenerate null function");
done:
    abk_bsys_free(S1);
    free(rc1); free(x); free(rbc);
    return rc;
}

/* Stage 1 start: the periodic record on our mesh with v = 0, the null function in tau. */
int bvp_cyl_start1(bvp *B)
{
    abk_work *w = B->w;
    const abk_solution *st = w->start;
    bvp_pt *X = &B->cur;
    const int n = B->n, nu = B->nu;
    int rn = 0, rm = 0;
    double *rtm = NULL;
    int rc = bvp_record_mesh(B, st, &rn, &rm, &rtm);
    if (rc != ABK_OK) return rc;
    const int nold = st->npar < B->npa ? st->npar : B->npa;
    memcpy(X->par, st->par, sizeof(double) * nold);
    if (!(X->par[10] > 0.0)) {
        free(rtm);
        return abk_fail(w, ABK_ERR_START, "the periodic record (label %d) has period PAR(11) = %g",
                        st->lab, X->par[10]);
    }
    if (B->lk == ABK_TY_TR && !(X->par[B->ip_ang] > 0.0 && X->par[B->ip_ang] < M_PI + 1e-9)) {
        free(rtm);
        return abk_fail(w, ABK_ERR_START, "the torus record (label %d) has no angle in PAR(12) (got %g)",
                        st->lab, X->par[B->ip_ang]);
    }
    /* the mesh: the record's when NTST agrees, else adapted to the record's u */
    double *ub = calloc((size_t)B->ntpl * nu, sizeof(double));
    double *scr = calloc((size_t)rn * (nu + 3) + 2, sizeof(double));
    if (!ub || !scr) { free(rtm); free(ub); free(scr); return abk_fail(w, ABK_ERR_NOMEM, "out of memory"); }
    if (rn == B->N) memcpy(B->tm, rtm, sizeof(double) * (rn + 1));
    else if (abk_mesh_adapt(nu, rn, rm, rtm, st->u, 1, B->N, B->tm, scr) < 0) abk_mesh_uniform(B->N, B->tm);
    abk_colloc_tpoints(&B->col, B->N, B->tm, B->t);
    abk_colloc_qweights(&B->col, B->N, B->tm, B->wq);
    abk_mesh_interp(nu, rn, rm, rtm, st->u, B->N, B->m, B->tm, ub, B->tbuf);
    memset(X->u, 0, sizeof(double) * (size_t)B->ntpl * n);
    for (int q = 0; q < B->ntpl; q++) memcpy(X->u + (size_t)q * n, ub + (size_t)q * nu, sizeof(double) * nu);
    free(rtm); free(ub); free(scr);
    X->par[B->ip_nrm] = 0.0;
    if (B->ip_th >= 0) X->par[B->ip_th] = 0.0;
    if (B->lk == ABK_TY_BPC && B->ip_ang >= 0) X->par[B->ip_ang] = 0.0;   /* the unfolding beta */
    rc = null_function(B);
    if (rc > 0 || rc == ABK_ERR_NONFINITE) {
        if (bvp_user_error(B, rc) == 1) return abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
    }
    if (rc != ABK_OK) return rc;
    X->have_ev = 0; X->stable = -1; X->niter = 0;
    for (int e = 0; e < BVP_MAXEV; e++) X->fn[e] = NAN;
    X->bp_sign = 0; X->bp_log = NAN; X->tr_angle = NAN;
    return ABK_OK;
}

/* Stage 1: the points (u, s v, s theta), N = s^2 int(|v|^2 + theta^2), of the straight branch
 * from v = 0 along the null function, s by the usual step control (a linear problem: each
 * step is one Newton correction and the convergence check, AUTO's 2 iterations); NMX points,
 * the last an EP of the locus type. */
int bvp_cyl_stage1(bvp *B)
{
    abk_work *w = B->w;
    const abk_settings *s = B->s;
    bvp_pt *X = &B->cur, *Y = &B->nxt;
    const int n = B->n, nu = B->nu, ntpl = B->ntpl;
    const int lth = B->ip_th >= 0 ? bvp_slot(B, B->ip_th) : -1;
    double nv2 = 0.0;
    for (int q = 0; q < ntpl; q++)
        for (int c = nu; c < n; c++) nv2 += B->wq[q] * X->tau[(size_t)q * n + c] * X->tau[(size_t)q * n + c];
    const double th = lth >= 0 ? X->tau[(size_t)ntpl * n + lth] : 0.0;
    nv2 += th * th;
    const int nmx = s->nmx > 0 ? s->nmx : 5;
    double ds = s->ds;
    if (fabs(ds) > s->dsmax) ds = ds < 0 ? -s->dsmax : s->dsmax;
    double sa = 0.0;
    w->ntot = 0;
    w->nbranches++;
    w->info.nbranches = w->nbranches;
    for (int k = 0; k < nmx; k++) {
        bvp_pt_copy(B, Y, X);
        for (int q = 0; q < ntpl; q++)
            for (int c = nu; c < n; c++) Y->u[(size_t)q * n + c] = sa * X->tau[(size_t)q * n + c];
        if (B->ip_th >= 0) Y->par[B->ip_th] = sa * th;
        Y->par[B->ip_nrm] = sa * sa * nv2;
        Y->niter = k ? 2 : 0;
        const double ds_next = k ? abk_adapt_ds(s, ds, 2) : ds;
        const int last = k == nmx - 1;
        const int itp = last ? ABK_TY_EP + 10 * B->lk : 0;
        const int lab = itp ? abk_new_label(w, itp) : 0;
        int rc = bvp_emit_point(B, Y, itp, lab, k == 0, ds_next);
        if (rc != ABK_OK) return rc;
        if (w->stop_requested) return ABK_OK;
        if (k) ds = ds_next;
        sa += ds;
    }
    return ABK_OK;
}

/* ---------------------------------------------------------------- multipliers */

/* The extended collocation system is block lower triangular (the u equations do not
 * involve v), so its interval transfer matrices are too, and their u-u blocks are the
 * transfer matrices of u alone: Y = [Phi_j]_uu Q, from A_j, B_j of the extended factors. */
static int uu_factor(void *ctx, int j, const double *Q, double *Y)
{
    bvp *B = ctx;
    const abk_bsys *S = B->S;
    const int n = B->n, nu = B->nu;
    int ld = 0;
    const double *A = abk_bsys_A(S, j, &ld);
    double *X = B->cfs;   /* n x nu */
    for (int c = 0; c < nu; c++)
        for (int r = 0; r < n; r++) {
            double s = 0.0;
            for (int k = 0; k < nu; k++) s += A[r + (size_t)k * ld] * Q[k + (size_t)c * nu];
            X[r + (size_t)c * n] = -s;
        }
    abk_dk_lu_solve(n, S->blu + (size_t)j * n * n, n, S->ipb + (size_t)j * n, X, n, nu);
    for (int c = 0; c < nu; c++)
        for (int r = 0; r < nu; r++) Y[r + (size_t)c * nu] = X[r + (size_t)c * n];
    return 0;
}

/* Floquet multipliers of the orbit u of a locus point, from the factorisation of its
 * own Jacobian (with want_b); the PD / TR test functions are not used on a locus. */
void bvp_cyl_multipliers(bvp *B, bvp_pt *X)
{
    if (B->lk == ABK_TY_BPC) return;   /* u is coupled to w through beta */
    const abk_bsys *S = B->S;
    const int n = B->n, nu = B->nu;
    if (!S->have_b) return;
    if (!B->cfw) B->cfw = abk_floquet_new(nu, B->N);
    if (!B->cfs) B->cfs = calloc((size_t)n * nu, sizeof(double));
    if (!B->cfw || !B->cfs) return;
    for (int j = 0; j < S->N; j++) {
        const double *bl = S->blu + (size_t)j * n * n;
        for (int k = 0; k < n; k++)
            if (bl[k + k * n] == 0.0) return;
    }
    if (abk_floquet_product(B->cfw, B->N, uu_factor, B, X->ev_re, X->ev_im, X->ev_log) != 0) return;
    abk_floquet_sort(nu, X->ev_re, X->ev_im, X->ev_log);
    X->have_ev = 1;
    X->nins = abk_floquet_nins(nu, X->ev_log);
    X->stable = X->nins == nu;
    X->ev_bad = 0;
}
