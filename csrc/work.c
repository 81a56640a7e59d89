/*
 * work.c -- the kernel's public entry points: default settings, setup
 * (validation, deep copy of the start record, workspaces), solve (dispatch
 * on IPS), info, cleanup.
 */
#include "internal.h"
#include "output.h"
#include "loci.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The periodic driver lives in cont_bvp.c, written separately; a weak
 * reference keeps the library linkable (and IPS=2 reported unsupported)
 * while that file is absent. */
extern int abk_bvp_solve(abk_work *w) __attribute__((weak));

const char *abk_version(void) { return "abk 0.1 (algebraic continuation)"; }

void abk_default_settings(abk_settings *s)
{
    memset(s, 0, sizeof *s);
    const double big = 0.99995 * DBL_MAX;   /* AUTO's default window: +-0.99995 HUGE */
    s->ndim = 2;
    s->ips = 1;
    s->ilp = 1;
    s->isw = 1;
    s->isp = 2;
    s->iplt = 0;
    s->ntst = 20;
    s->ncol = 4;
    s->iad = 3;
    s->nmx = 0;
    s->npr = 0;
    s->mxbf = 10;
    s->iis = 3;
    s->iid = 2;
    s->itmx = 9;
    s->itnw = 5;
    s->nwtn = 3;
    s->jac = 0;
    s->iads = 1;
    s->npar = ABK_NPARX;
    s->rl0 = -big;
    s->rl1 = big;
    s->a0 = -big;
    s->a1 = big;
    s->epsl = 1e-7;
    s->epsu = 1e-7;
    s->epss = 1e-5;
    s->ds = 0.01;
    s->dsmin = 0.005;
    s->dsmax = 0.1;
    s->nicp = 1;
    s->icp[0] = 1;
    s->ibr = 1;
    s->ibr_next = 2;
    s->lab0 = 0;
    s->start_type = 0;
    s->start_labelled = 1;
}

static int in_range(int n) { return n >= 0 && n <= ABK_MAXLIST; }

static int validate(abk_work *w)
{
    const abk_settings *s = &w->s;
    if (s->ndim < 1) return abk_fail(w, ABK_ERR_SETTINGS, "NDIM = %d: must be at least 1", s->ndim);
    if (s->nicp < 1 || s->nicp > ABK_MAXLIST)
        return abk_fail(w, ABK_ERR_SETTINGS, "ICP must list 1..%d parameters (got %d)", ABK_MAXLIST,
                        s->nicp);
    if (!in_range(s->nthl) || !in_range(s->nthu) || !in_range(s->nuzr) || !in_range(s->nuzstop) ||
        !in_range(s->nsp) || !in_range(s->nstop))
        return abk_fail(w, ABK_ERR_SETTINGS, "a THL/THU/UZR/UZSTOP/SP/STOP list has more than %d entries",
                        ABK_MAXLIST);
    for (int i = 0; i < s->nicp; i++)
        if (s->icp[i] < 1 || s->icp[i] > w->npar_alloc)
            return abk_fail(w, ABK_ERR_SETTINGS, "ICP(%d) = %d is not a parameter index 1..%d", i + 1,
                            s->icp[i], w->npar_alloc);
    for (int i = 0; i < s->nthl; i++)
        if (s->thl[i].index < 1 || s->thl[i].index > w->npar_alloc)
            return abk_fail(w, ABK_ERR_SETTINGS, "THL index %d is not a parameter index", s->thl[i].index);
    for (int i = 0; i < s->nthu; i++)
        if (s->thu[i].index < 1 || s->thu[i].index > s->ndim)
            return abk_fail(w, ABK_ERR_SETTINGS, "THU index %d is not a state index 1..%d",
                            s->thu[i].index, s->ndim);
    for (int i = 0; i < s->nuzr; i++) {
        int k = abs(s->uzr[i].index);
        if (k < 1 || k > w->npar_alloc)
            return abk_fail(w, ABK_ERR_SETTINGS, "UZR index %d is not a parameter index", s->uzr[i].index);
    }
    for (int i = 0; i < s->nuzstop; i++) {
        int k = abs(s->uzstop[i].index);
        if (k < 1 || k > w->npar_alloc)
            return abk_fail(w, ABK_ERR_SETTINGS, "UZSTOP index %d is not a parameter index",
                            s->uzstop[i].index);
    }
    if (!(s->ds != 0.0) || !isfinite(s->ds))
        return abk_fail(w, ABK_ERR_SETTINGS, "DS = %g: must be finite and non-zero", s->ds);
    if (!(s->dsmin > 0.0) || !(s->dsmax >= s->dsmin) || !isfinite(s->dsmax))
        return abk_fail(w, ABK_ERR_SETTINGS, "need 0 < DSMIN <= DSMAX (got DSMIN = %g, DSMAX = %g)",
                        s->dsmin, s->dsmax);
    if (!(s->epsl > 0.0) || !(s->epsu > 0.0) || !(s->epss >= 0.0))
        return abk_fail(w, ABK_ERR_SETTINGS, "EPSL, EPSU must be > 0 and EPSS >= 0");
    if (s->itnw < 1) return abk_fail(w, ABK_ERR_SETTINGS, "ITNW = %d: must be at least 1", s->itnw);
    if (s->itmx < 0) return abk_fail(w, ABK_ERR_SETTINGS, "ITMX = %d: must be >= 0", s->itmx);
    if (s->nwtn < 0) return abk_fail(w, ABK_ERR_SETTINGS, "NWTN = %d: must be >= 0", s->nwtn);
    if (s->jac < -1 || s->jac > 1)
        return abk_fail(w, ABK_ERR_SETTINGS, "JAC = %d: must be -1, 0 or 1", s->jac);
    if (s->nmx < 0) return abk_fail(w, ABK_ERR_SETTINGS, "NMX = %d: must be >= 0", s->nmx);
    if (!w->prob.user || !w->prob.user->func)
        return abk_fail(w, ABK_ERR_SETTINGS, "the problem has no func routine");
    if (s->ips == 0 || s->ips == 1) {
        if (s->isw != 1 && s->isw != -1 && s->isw != 2 && s->isw != 3)
            return abk_fail(w, ABK_ERR_UNSUPPORTED,
                            "ISW = %d with IPS = %d (fold/Hopf/BP loci) is not implemented in this kernel",
                            s->isw, s->ips);
    } else if (s->ips != 2) {
        return abk_fail(w, ABK_ERR_UNSUPPORTED, "IPS = %d is not implemented in this kernel (0, 1, 2 are)",
                        s->ips);
    }
    return ABK_OK;
}

static int copy_start(abk_work *w, const abk_solution *st)
{
    int ntpl = st->ntpl > 0 ? st->ntpl : 1;
    int nd = st->ndim;
    int np = st->npar > 0 ? st->npar : 0;
    int nf = st->nfpr > 0 && st->icp && st->rldot ? st->nfpr : 0;
    if (nd < 1 || !st->u)
        return abk_fail(w, ABK_ERR_SETTINGS, "the start record has no solution values");
    /* An ordinary run (|ISW| = 1) from a point of a two-parameter curve (fold / Hopf / BP
     * curve of equilibria: 2n+1 or 2n+2 values; LPC / PD / TR / BP curve of cycles: 2n, 3n,
     * 4n per mesh point): as AUTO, take the state part, the first NDIM values of each point.
     * The record's direction is the curve's, not the new branch's: it is dropped, so the
     * start computes its own tangent. */
    const int narrow = (w->s.isw == 1 || w->s.isw == -1) && nd > w->s.ndim &&
                       (w->s.ips == 0 || w->s.ips == 1 || w->s.ips == 2);
    const int keep = narrow ? w->s.ndim : nd;
    if (narrow) nf = 0;
    if ((w->s.ips == 0 || w->s.ips == 1) && keep != w->s.ndim && w->s.isw != 2 && w->s.isw != 3)
        return abk_fail(w, ABK_ERR_SETTINGS,
                        "the start record (label %d) has %d values per point but NDIM = %d", st->lab, nd,
                        w->s.ndim);
    size_t nt = (size_t)ntpl, nu = nt * keep;
    size_t total = nt + nu + (size_t)np + (size_t)nf + (nf && st->udot ? nu : 0);
    w->start = calloc(1, sizeof *w->start);
    w->start_store = calloc(total > 0 ? total : 1, sizeof(double));
    w->start_istore = calloc(nf > 0 ? (size_t)nf : 1, sizeof(int));
    if (!w->start || !w->start_store || !w->start_istore)
        return abk_fail(w, ABK_ERR_NOMEM, "out of memory copying the start record");
    *w->start = *st;
    w->start->ntpl = ntpl;
    w->start->ndim = keep;
    w->start->npar = np;
    w->start->nfpr = nf;
    double *q = w->start_store;
    double *t = q;
    q += nt;
    if (st->t) memcpy(t, st->t, nt * sizeof(double));
    w->start->t = t;
    if (narrow) {
        for (size_t j = 0; j < nt; j++)
            memcpy(q + j * (size_t)keep, st->u + j * (size_t)nd, sizeof(double) * (size_t)keep);
    } else {
        memcpy(q, st->u, nu * sizeof(double));
    }
    w->start->u = q;
    q += nu;
    if (np) memcpy(q, st->par, (size_t)np * sizeof(double));
    w->start->par = q;
    q += np;
    if (nf) {
        memcpy(w->start_istore, st->icp, (size_t)nf * sizeof(int));
        memcpy(q, st->rldot, (size_t)nf * sizeof(double));
        w->start->icp = w->start_istore;
        w->start->rldot = q;
        q += nf;
        if (st->udot) {
            memcpy(q, st->udot, nu * sizeof(double));
            w->start->udot = q;
        } else {
            w->start->udot = NULL;
        }
    } else {
        w->start->icp = NULL;
        w->start->rldot = NULL;
        w->start->udot = NULL;
    }
    return ABK_OK;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* abk_setup's part of the solve time (allocation, the start record's copy): its
 * work is the solver's, as AUTO's own set-up is inside its Total Time */
static int setup(abk_work *w, const abk_problem *prob, const abk_settings *settings,
                 const abk_solution *start, const abk_callbacks *cb);

int abk_setup(abk_work **work, const abk_problem *prob, const abk_settings *settings,
              const abk_solution *start, const abk_callbacks *cb)
{
    if (!work) return ABK_ERR_SETTINGS;
    double t0 = now_seconds();
    *work = NULL;
    abk_work *w = calloc(1, sizeof *w);
    if (!w) return ABK_ERR_NOMEM;
    *work = w;
    int rc = setup(w, prob, settings, start, cb);
    w->setup_seconds = now_seconds() - t0;
    return rc;
}

static int setup(abk_work *w, const abk_problem *prob, const abk_settings *settings,
                 const abk_solution *start, const abk_callbacks *cb)
{
    if (!prob || !settings) return abk_fail(w, ABK_ERR_SETTINGS, "abk_setup needs a problem and settings");
    w->prob = *prob;
    w->s = *settings;
    if (cb) w->cb = *cb;
    int orc = abk_output_open(w);   /* opened first, as the Python writers open theirs before a run */
    if (orc != ABK_OK) return orc;

    int np = w->s.npar > ABK_NPARX ? w->s.npar : ABK_NPARX;
    if (start && start->npar > np) np = start->npar;
    w->npar_alloc = np;

    int rc = validate(w);
    if (rc != ABK_OK) return rc;
    if (start) {
        rc = copy_start(w, start);
        if (rc != ABK_OK) return rc;
    }

    int n = w->s.ndim;
    w->fd_n = n;
    w->fd_f0 = calloc((size_t)n, sizeof(double));
    w->fd_f1 = calloc((size_t)n, sizeof(double));
    w->fd_u = calloc((size_t)n, sizeof(double));
    w->fd_par = calloc((size_t)np, sizeof(double));
    w->fd_dummy = calloc((size_t)n * (size_t)(n > np ? n : np), sizeof(double));
    if (!w->fd_f0 || !w->fd_f1 || !w->fd_u || !w->fd_par || !w->fd_dummy)
        return abk_fail(w, ABK_ERR_NOMEM, "out of memory for finite-difference scratch");

    if (w->s.ips == 0 || w->s.ips == 1) {
        rc = abk_ae_alloc(w);
        if (rc != ABK_OK) return rc;
    }
    return ABK_OK;
}

int abk_solve(abk_work *w)
{
    if (!w) return ABK_ERR_SETTINGS;
    if (w->info.status < 0) return w->info.status;   /* setup failed */
    memset(&w->info, 0, sizeof w->info);
    w->ibr = w->s.ibr > 0 ? w->s.ibr : 1;
    w->next_ibr = w->s.ibr_next > 0 ? w->s.ibr_next : w->ibr + 1;
    w->ntot = 0;
    w->lab = w->s.lab0 > 0 ? w->s.lab0 : 0;
    memset(w->type_count, 0, sizeof w->type_count);
    w->uz_count = 0;
    w->npoints_total = 0;
    w->stop_requested = 0;
    w->nbranches = 0;
    w->any_mx = 0;

    double t0 = now_seconds();
    int rc;
    if ((w->s.ips == 0 || w->s.ips == 1) && (w->s.isw == 2 || w->s.isw == 3)) {
        rc = abk_loci_solve(w);   /* fold / Hopf / BP curves (cont_loci.c, cont_bploci.c) */
    } else if (w->s.ips == 0 || w->s.ips == 1) {
        rc = abk_ae_solve(w);
    } else if (w->s.ips == 2) {
        if (abk_bvp_solve)
            rc = abk_bvp_solve(w);
        else
            rc = abk_fail(w, ABK_ERR_UNSUPPORTED,
                          "IPS = 2 (periodic orbits) is not available: this library was built "
                          "without the periodic driver (cont_bvp.c)");
    } else {
        rc = abk_fail(w, ABK_ERR_UNSUPPORTED, "IPS = %d is not implemented", w->s.ips);
    }
    /* the last rows sit in stdio's buffers: a full disk shows only when they go out,
     * and a run whose files are incomplete must not end in ABK_OK */
    if (abk_output_flush(w) != ABK_OK) rc = ABK_ERR_IO;
    w->info.solve_seconds = w->setup_seconds + (now_seconds() - t0);
    if (rc >= 0) w->info.status = rc;
    else if (w->info.status >= 0) w->info.status = rc;
    w->info.npoints = w->npoints_total;
    if (w->nbranches > w->info.nbranches) w->info.nbranches = w->nbranches;
    return w->info.status;
}

const abk_info *abk_get_info(const abk_work *w) { return w ? &w->info : NULL; }

void abk_cleanup(abk_work *w)
{
    if (!w) return;
    abk_output_close(w);
    abk_ae_free(w);
    free(w->start);
    free(w->start_store);
    free(w->start_istore);
    free(w->fd_f0);
    free(w->fd_f1);
    free(w->fd_u);
    free(w->fd_par);
    free(w->fd_dummy);
    free(w);
}
