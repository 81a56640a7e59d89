/*
 * run_ae.c -- test driver for the algebraic kernel.  Links the kernel
 * (csrc/ *.c) and ONE user equations file; runs a hard-coded AUTO constants
 * case (the c. files of tests/data/auto07p, with AUTO's INIT
 * adjustments applied), optionally with KEY=VALUE overrides, and prints
 * every point as a b.-style row.
 *
 *   run_ae CASE [KEY=VALUE ...] [--golden b.FILE] [--check] [--quiet]
 *
 * CASE: ab1 | lor1 | pf | ab8 | case1a | case1b (ABHV Case 1, constants/c.case1a/b,
 * with the generated ABHV user file).  --golden compares the run with an AUTO b. file (same
 * branch sections, same sequence of special-point types, labelled values);
 * --check asserts the known answers of the case.  Exit status 0 = all
 * requested checks passed.
 */
#define ABK_KERNEL_SIDE
#include "abk.h"

#include <ctype.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

extern const user_function_list user;

/* ---- collected points ---------------------------------------------------- */
#define RMAXD 8
#define RMAXP 40
typedef struct {
    int ibr, pt, itp, lab, newb, stable, nins, niter;
    double p, l2, u[RMAXD], par[RMAXP], ev_re[RMAXD], ev_im[RMAXD], rldot, udot[RMAXD], ds_next;
    double fn_lp, fn_bp, fn_hb;
    int ndim, nev, npar, icp0;
} rec;

typedef struct {
    rec *r;
    int n, cap;
    int quiet;
    int nmsg;
} run_data;

static const char *tyname(int itp)
{
    switch (itp % 10) {
    case 1: return "BP";
    case 2: return "LP";
    case 3: return "HB";
    case 4: return "RG";
    case -4: return "UZ";
    case 9: return "EP";
    case -9: return "MX";
    default: return "  ";
    }
}

static int on_point(void *ctx, const abk_point *p)
{
    run_data *d = ctx;
    if (d->n == d->cap) {
        d->cap = d->cap ? 2 * d->cap : 256;
        rec *nr = realloc(d->r, sizeof(rec) * (size_t)d->cap);
        if (!nr) return 1;
        d->r = nr;
    }
    rec *q = &d->r[d->n++];
    memset(q, 0, sizeof *q);
    q->ibr = p->ibr;
    q->pt = p->ntot;
    q->itp = p->itp;
    q->lab = p->lab;
    q->newb = p->new_branch;
    q->stable = p->stable;
    q->nins = p->nins;
    q->niter = p->niter;
    q->p = p->par[p->icp[0] - 1];
    q->l2 = p->measure;
    q->ndim = p->ndim;
    for (int i = 0; i < p->ndim && i < RMAXD; i++) q->u[i] = p->u[i];
    q->npar = p->npar < RMAXP ? p->npar : RMAXP;
    for (int i = 0; i < q->npar; i++) q->par[i] = p->par[i];
    q->nev = p->nev;
    for (int i = 0; i < p->nev && i < RMAXD; i++) {
        q->ev_re[i] = p->ev_re[i];
        q->ev_im[i] = p->ev_im[i];
    }
    q->rldot = p->rldot ? p->rldot[0] : NAN;
    for (int i = 0; i < p->ndim && i < RMAXD && p->udot; i++) q->udot[i] = p->udot[i];
    q->icp0 = p->icp[0];
    q->ds_next = p->ds_next;
    q->fn_lp = p->fn_lp;
    q->fn_bp = p->fn_bp;
    q->fn_hb = p->fn_hb;
    if (!d->quiet) {
        if (p->new_branch) printf("  BR    PT  TY  LAB    PAR          L2-NORM       U(1)...\n");
        int spt = p->stable == 1 ? -p->ntot : p->ntot;
        printf("%4d%6d%4d%5d %-2s %18.10E %18.10E", p->ibr, spt, p->itp, p->lab,
               p->itp ? tyname(p->itp) : "  ", q->p, p->measure);
        for (int i = 0; i < p->ndim && i < 4; i++) printf(" %16.8E", p->u[i]);
        printf("  it=%d", p->niter);
        if (p->lab) {
            printf("  [nins %d", p->nins);
            for (int i = 0; i < p->nev && i < 4; i++) printf(" (%.4g%+.4gi)", p->ev_re[i], p->ev_im[i]);
            printf("]");
        }
        printf("\n");
    }
    return 0;
}

static void on_msg(void *ctx, int level, int ibr, int ntot, const char *msg)
{
    run_data *d = ctx;
    d->nmsg++;
    if (!d->quiet) printf("   msg[%d] BR %d PT %d: %s\n", level, ibr, ntot, msg);
}

/* ---- cases -------------------------------------------------------------------- */

/* AUTO's INIT adjustments the Python driver also applies */
static void effective(abk_settings *s)
{
    s->ds *= 1.0 + 1e-7;
    s->dsmax *= 1.0 + 1e-7;
    s->dsmin /= 1.0 + 1e-7;
    int np = s->npar;
    for (int i = 0; i < s->nicp; i++)
        if (s->icp[i] > np) np = s->icp[i];
    if ((s->ips == 1 || s->ips == -1 || s->ips == 2) && np < 11) np = 11;
    s->npar = np;
}

static int set_case(const char *name, abk_settings *s)
{
    abk_default_settings(s);
    if (!strcmp(name, "ab1")) {
        s->ndim = 2; s->ips = 1; s->ilp = 1; s->isp = 1; s->nmx = 100;
        s->rl0 = 0.0; s->rl1 = 0.15; s->a0 = 0.0; s->a1 = 100.0; s->npr = 100; s->mxbf = 10;
        s->itmx = 8; s->itnw = 5; s->nwtn = 3; s->jac = 0;
        s->epsl = 1e-6; s->epsu = 1e-6; s->epss = 1e-4;
        s->ds = 0.01; s->dsmin = 0.005; s->dsmax = 0.05; s->iads = 1; s->npar = 3;
    } else if (!strcmp(name, "lor1")) {
        s->ndim = 3; s->ips = 1; s->ilp = 1; s->isp = 1; s->nmx = 200;
        s->rl0 = 0.0; s->rl1 = 30.0; s->a0 = 0.0; s->a1 = 1000.0; s->npr = 200; s->mxbf = 10;
        s->itmx = 8; s->itnw = 5; s->nwtn = 3; s->jac = 0;
        s->epsl = 1e-7; s->epsu = 1e-7; s->epss = 1e-5;
        s->ds = 0.1; s->dsmin = 0.001; s->dsmax = 1.0; s->iads = 1; s->npar = 3;
        s->nuzr = 1; s->uzr[0].index = 1; s->uzr[0].value = 24.0;
    } else if (!strcmp(name, "pf")) {
        s->ndim = 1; s->ips = 1; s->ilp = 1; s->isp = 2; s->mxbf = 5; s->nmx = 50;
        s->rl0 = -1.0; s->rl1 = 1.0; s->a0 = 0.0; s->a1 = 10.0;
        s->ds = 0.1; s->dsmin = 0.001; s->dsmax = 0.2; s->npar = 1;
    } else if (!strcmp(name, "ab8")) {
        s->ndim = 8; s->ips = 1; s->ilp = 1; s->nmx = 100; s->rl1 = 0.15;
        s->ds = 0.01; s->dsmin = 0.005; s->dsmax = 0.05;
        s->epsl = 1e-6; s->epsu = 1e-6; s->epss = 1e-4;
    } else if (!strcmp(name, "hopf2")) {
        /* tests/c/hopf2.c: steps of 0.2 from p = 0 straddle both Hopf points */
        s->ndim = 4; s->ips = 1; s->isp = 1; s->nmx = 50; s->rl0 = -1.0; s->rl1 = 1.0;
        s->ds = 0.2; s->dsmin = 1e-3; s->dsmax = 0.2; s->npar = 1;
    } else if (!strcmp(name, "jump") || !strcmp(name, "sqrtend")) {
        /* tests/c/jump.c (MX) and tests/c/sqrtend.c (NaN from func) */
        s->ndim = 1; s->ips = 1; s->nmx = 200; s->rl0 = -5.0; s->rl1 = 5.0;
        s->ds = 0.05; s->dsmin = 1e-3; s->dsmax = 0.2; s->npar = 1;
    } else if (!strcmp(name, "case1a") || !strcmp(name, "case1b")) {
        /* constants/c.case1a / c.case1b: ABHV Case 1, delta_e [deg] at phi = 0.268 */
        s->ndim = 4; s->ips = 1; s->ilp = 1; s->isp = 2; s->isw = 1; s->mxbf = 10;
        s->nmx = 3000; s->npr = 0; s->rl0 = -10.0; s->rl1 = 40.0; s->a0 = 0.0; s->a1 = 1000.0;
        s->ds = name[5] == 'a' ? -0.01 : 0.01; s->dsmin = 1e-5; s->dsmax = 0.2; s->iads = 1;
        s->epsl = 1e-8; s->epsu = 1e-8; s->epss = 1e-7;
        s->itmx = 8; s->itnw = 7; s->nwtn = 3; s->jac = 1; s->npar = 12;
        s->nuzr = 2; s->uzr[0].index = 1; s->uzr[1].index = 1;
        s->uzr[0].value = name[5] == 'a' ? 12.5 : 15.0;
        s->uzr[1].value = name[5] == 'a' ? 8.79 : 25.0;
        s->nicp = 2;
        s->icp[0] = 1;
        s->icp[1] = 4;
        return 0;
    } else {
        return -1;
    }
    s->nicp = 1;
    s->icp[0] = 1;
    return 0;
}

static int apply_override(abk_settings *s, const char *kv)
{
    char key[32];
    const char *eq = strchr(kv, '=');
    if (!eq || eq - kv >= (long)sizeof key) return -1;
    memcpy(key, kv, (size_t)(eq - kv));
    key[eq - kv] = 0;
    const char *v = eq + 1;
    struct { const char *k; int *i; double *d; } tab[] = {
        {"NDIM", &s->ndim, 0}, {"IPS", &s->ips, 0}, {"ILP", &s->ilp, 0}, {"ISW", &s->isw, 0},
        {"ISP", &s->isp, 0}, {"IPLT", &s->iplt, 0}, {"NMX", &s->nmx, 0}, {"NPR", &s->npr, 0},
        {"MXBF", &s->mxbf, 0}, {"ITMX", &s->itmx, 0}, {"ITNW", &s->itnw, 0}, {"NWTN", &s->nwtn, 0},
        {"JAC", &s->jac, 0}, {"IADS", &s->iads, 0}, {"NPAR", &s->npar, 0},
        {"RL0", 0, &s->rl0}, {"RL1", 0, &s->rl1}, {"A0", 0, &s->a0}, {"A1", 0, &s->a1},
        {"EPSL", 0, &s->epsl}, {"EPSU", 0, &s->epsu}, {"EPSS", 0, &s->epss},
        {"DS", 0, &s->ds}, {"DSMIN", 0, &s->dsmin}, {"DSMAX", 0, &s->dsmax},
    };
    for (size_t k = 0; k < sizeof tab / sizeof tab[0]; k++) {
        if (strcasecmp(key, tab[k].k)) continue;
        if (tab[k].i) *tab[k].i = atoi(v);
        else *tab[k].d = atof(v);
        return 0;
    }
    if (!strcasecmp(key, "UZR")) {   /* UZR=i:v[,i:v...] */
        s->nuzr = 0;
        const char *q = v;
        while (*q && s->nuzr < ABK_MAXLIST) {
            int i;
            double x;
            int used;
            if (sscanf(q, "%d:%lf%n", &i, &x, &used) != 2) return -1;
            s->uzr[s->nuzr].index = i;
            s->uzr[s->nuzr].value = x;
            s->nuzr++;
            q += used;
            if (*q == ',') q++;
        }
        return 0;
    }
    if (!strcasecmp(key, "STOP") || !strcasecmp(key, "SP")) {   /* STOP=type:count[,..] */
        int *nn = !strcasecmp(key, "STOP") ? &s->nstop : &s->nsp;
        abk_spec *arr = !strcasecmp(key, "STOP") ? s->stop : s->sp;
        *nn = 0;
        const char *q = v;
        while (*q && *nn < ABK_MAXLIST) {
            int t, c, used;
            if (sscanf(q, "%d:%d%n", &t, &c, &used) != 2) return -1;
            arr[*nn].type = t;
            arr[*nn].count = c;
            (*nn)++;
            q += used;
            if (*q == ',') q++;
        }
        return 0;
    }
    return -1;
}

/* ---- golden b. files ------------------------------------------------------------ */
typedef struct {
    int br, pt, ty, lab;
    double v[10];
    int nv;
    int section;
} grow;

static int read_golden(const char *path, grow **out)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[4096];
    int n = 0, cap = 256, section = -1, prev_header = 1;
    grow *g = malloc(sizeof(grow) * (size_t)cap);
    if (!g) {
        fclose(f);
        return -1;
    }
    while (fgets(line, sizeof line, f)) {
        int br;
        if (sscanf(line, "%d", &br) != 1) continue;
        if (br == 0) {
            prev_header = 1;
            continue;
        }
        if (n == cap) {
            cap *= 2;
            grow *ng = realloc(g, sizeof(grow) * (size_t)cap);
            if (!ng) break;
            g = ng;
        }
        grow *r = &g[n];
        char *p = line;
        long v[4];
        for (int k = 0; k < 4; k++) v[k] = strtol(p, &p, 10);
        r->br = (int)v[0];
        r->pt = (int)v[1];
        r->ty = (int)v[2];
        r->lab = (int)v[3];
        r->nv = 0;
        while (r->nv < 10) {
            char *e;
            double x = strtod(p, &e);
            if (e == p) break;
            r->v[r->nv++] = x;
            p = e;
        }
        if (prev_header || abs(r->pt) == 1) section++;
        prev_header = 0;
        r->section = section;
        n++;
    }
    fclose(f);
    *out = g;
    return n;
}

/* tol_special: each labelled point's parameter (BP LP HB UZ EP), relative to max(1, |p|);
 * tol_rows: the row-by-row |dPAR| + |dL2| over the first section, every row of which must
 * line up by PT with AUTO's (the bound is the run's own, from --golden-rows) */
static int compare_golden(const run_data *d, const char *path, double tol_special, double tol_rows)
{
    grow *g = NULL;
    int ng = read_golden(path, &g);
    if (ng < 0) {
        printf("GOLDEN: cannot read %s\n", path);
        return 1;
    }
    int fail = 0;
    /* sections */
    int gsec = ng ? g[ng - 1].section + 1 : 0, rsec = 0;
    for (int i = 0; i < d->n; i++) rsec += d->r[i].newb;
    printf("GOLDEN %s: sections AUTO %d, ours %d; rows AUTO %d, ours %d\n", path, gsec, rsec, ng, d->n);
    if (gsec != rsec) fail = 1;
    /* labelled sequence */
    int ig = 0, ir = 0, nlab_g = 0, nlab_r = 0;
    for (int i = 0; i < ng; i++) nlab_g += g[i].ty != 0;
    for (int i = 0; i < d->n; i++) nlab_r += d->r[i].itp != 0;
    if (nlab_g != nlab_r) {
        printf("GOLDEN: %d labelled rows in AUTO, %d in ours\n", nlab_g, nlab_r);
        fail = 1;
    }
    while (1) {
        while (ig < ng && g[ig].ty == 0) ig++;
        while (ir < d->n && d->r[ir].itp == 0) ir++;
        if (ig >= ng || ir >= d->n) break;
        const grow *a = &g[ig];
        const rec *b = &d->r[ir];
        int bpt = b->stable == 1 ? -b->pt : b->pt;
        double rel = fabs(a->v[0] - b->p) / (fabs(a->v[0]) > 1.0 ? fabs(a->v[0]) : 1.0);
        int tymatch = a->ty == b->itp && a->lab == b->lab && a->br == b->ibr;
        int base = a->ty % 10;
        int tight = base == 1 || base == 2 || base == 3 || base == -4 || base == 9;
        int bad = !tymatch || (tight && rel > tol_special);
        printf("  %s AUTO BR %d PT %5d TY %3d LAB %2d p %.11g | ours BR %d PT %5d TY %3d LAB %2d p %.11g "
               "(rel %.2e)%s%s\n",
               bad ? "!!" : "ok", a->br, a->pt, a->ty, a->lab, a->v[0], b->ibr, bpt, b->itp, b->lab, b->p, rel,
               a->pt != bpt ? "  [PT differs]" : "", tymatch ? "" : "  [TYPE/LAB/BR MISMATCH]");
        if (bad) fail = 1;
        ig++;
        ir++;
    }
    /* row-by-row agreement where the point numbers line up */
    double maxdev = 0.0;
    int ncmp = 0, nsign = 0;
    for (int i = 0, j = 0; i < ng && j < d->n; i++, j++) {
        if (g[i].section != g[0].section) break;
        int bpt = d->r[j].stable == 1 ? -d->r[j].pt : d->r[j].pt;
        if (abs(g[i].pt) != d->r[j].pt) break;
        double dev = fabs(g[i].v[0] - d->r[j].p) + fabs(g[i].v[1] - d->r[j].l2);
        if (dev > maxdev) maxdev = dev;
        ncmp++;
        if ((g[i].pt < 0) != (bpt < 0)) nsign++;
    }
    int nfirst = 0;
    while (nfirst < ng && g[nfirst].section == g[0].section) nfirst++;
    int rows_bad = ncmp != nfirst || nsign != 0 || !(maxdev <= tol_rows);
    printf("GOLDEN: %s %d of %d rows aligned by PT, max |dPAR|+|dL2| = %.3e (bound %.1e), "
           "stability-sign differences %d\n", rows_bad ? "!!" : "ok", ncmp, nfirst, maxdev, tol_rows, nsign);
    if (rows_bad) fail = 1;
    free(g);
    return fail;
}

/* ---- known answers ------------------------------------------------------------ */
static const rec *find_lab(const run_data *d, int base, int k)
{
    for (int i = 0; i < d->n; i++)
        if (d->r[i].itp % 10 == base && --k == 0) return &d->r[i];
    return NULL;
}

static int count_type(const run_data *d, int base)
{
    int c = 0;
    for (int i = 0; i < d->n; i++) c += d->r[i].itp % 10 == base;
    return c;
}

static int expect(int ok, const char *what, double got, double want)
{
    printf("CHECK %-4s %-44s got %.12g want %.12g\n", ok ? "ok" : "FAIL", what, got, want);
    return ok ? 0 : 1;
}

static double relerr(double a, double b) { return fabs(a - b) / fabs(b); }

static int check_case(const char *name, const run_data *d, int status)
{
    int f = 0;
    f += expect(status == 0, "run status", status, 0);
    if (!strcmp(name, "ab1") || !strcmp(name, "ab8")) {
        const rec *l1 = find_lab(d, 2, 1), *l2 = find_lab(d, 2, 2);
        /* truth: det F_u = 0 solved with mpmath (30 digits); AUTO: 0.10573897826, 0.088931846186 */
        f += expect(l1 && relerr(l1->p, 0.10573897827165065) <= 1e-8, "LP 1 p1 (truth 0.1057389782717, rel 1e-8)",
                    l1 ? l1->p : NAN, 0.10573897827165065);
        f += expect(l2 && relerr(l2->p, 0.08893184618577280) <= 1e-8, "LP 2 p1 (truth 0.0889318461858, rel 1e-8)",
                    l2 ? l2->p : NAN, 0.08893184618577280);
        f += expect(l1 && relerr(l1->p, 0.10573897826) <= 1e-6, "LP 1 vs AUTO 0.10573897826 (rel 1e-6)",
                    l1 ? l1->p : NAN, 0.10573897826);
        f += expect(l2 && relerr(l2->p, 0.088931846186) <= 1e-6, "LP 2 vs AUTO 0.088931846186 (rel 1e-6)",
                    l2 ? l2->p : NAN, 0.088931846186);
        f += expect(count_type(d, 2) == 2, "exactly two LP", count_type(d, 2), 2);
        if (!strcmp(name, "ab1")) {
            const rec *h = find_lab(d, 3, 1);
            /* truth: trace F_u = 0 on the branch, mpmath; AUTO's 0.13089964372 is off by
             * 3.1e-6 (located to EPSS = 1e-4 only) */
            f += expect(h && relerr(h->p, 0.13090004482004332) <= 1e-8, "HB p1 (truth 0.1309000448200, rel 1e-8)",
                        h ? h->p : NAN, 0.13090004482004332);
            f += expect(h && relerr(h->p, 0.13089964372) <= 5e-6, "HB vs AUTO 0.13089964372 (rel 5e-6)",
                        h ? h->p : NAN, 0.13089964372);
            f += expect(h && fabs(h->par[10] - 1.5677491465273) <= 1e-8, "HB period 2 pi/omega (truth)",
                        h ? h->par[10] : NAN, 1.5677491465273);
            f += expect(count_type(d, 3) == 1, "exactly one HB", count_type(d, 3), 1);
            const rec *e = find_lab(d, 9, 2);
            f += expect(e && e->p > 0.15 && e->p < 0.16, "EP just past RL1 = 0.15", e ? e->p : NAN, 0.15124149320);
        }
    } else if (!strcmp(name, "lor1")) {
        const rec *h = find_lab(d, 3, 1), *u = find_lab(d, -4, 1);
        f += expect(h && relerr(h->p, 470.0 / 19.0) <= 1e-7, "HB at r = 470/19 (rel 1e-7)", h ? h->p : NAN,
                    470.0 / 19.0);
        f += expect(u && fabs(u->p - 24.0) <= 1e-6, "UZ at r = 24 (abs 1e-6)", u ? u->p : NAN, 24.0);
        f += expect(count_type(d, 3) == 1, "exactly one HB", count_type(d, 3), 1);
    } else if (!strcmp(name, "pf")) {
        const rec *b = find_lab(d, 1, 1);
        f += expect(b && fabs(b->p) <= 1e-6, "BP at p = 0 (abs 1e-6)", b ? b->p : NAN, 0.0);
        int nsec = 0;
        for (int i = 0; i < d->n; i++) nsec += d->r[i].newb;
        f += expect(nsec == 3, "three branch sections (1 + both directions at the BP)", nsec, 3);
        const rec *e2 = find_lab(d, 9, 3), *e3 = find_lab(d, 9, 4);
        f += expect(e2 && e2->ibr == 2 && fabs(e2->u[0] - sqrt(e2->p)) < 1e-6 && e2->u[0] > 0,
                    "branch 2 (+): u = +sqrt(p) at its EP", e2 ? e2->u[0] : NAN, e2 ? sqrt(e2->p) : NAN);
        f += expect(e3 && e3->ibr == 2 && fabs(e3->u[0] + sqrt(e3->p)) < 1e-6 && e3->u[0] < 0,
                    "branch 2 (-): u = -sqrt(p) at its EP", e3 ? e3->u[0] : NAN, e3 ? -sqrt(e3->p) : NAN);
    } else if (!strcmp(name, "hopf2")) {
        const rec *h1 = find_lab(d, 3, 1), *h2 = find_lab(d, 3, 2);
        f += expect(count_type(d, 3) == 2, "two Hopf points", count_type(d, 3), 2);
        f += expect(h1 && fabs(h1->p - 0.30) < 1e-8, "HB 1 at p = 0.30", h1 ? h1->p : NAN, 0.30);
        f += expect(h2 && fabs(h2->p - 0.31) < 1e-8, "HB 2 at p = 0.31", h2 ? h2->p : NAN, 0.31);
        f += expect(h1 && fabs(h1->par[10] - 2 * M_PI) < 1e-6, "HB 1 period 2 pi", h1 ? h1->par[10] : NAN, 2 * M_PI);
        f += expect(h2 && fabs(h2->par[10] - M_PI) < 1e-6, "HB 2 period pi", h2 ? h2->par[10] : NAN, M_PI);
    } else if (!strcmp(name, "case1a")) {
        int nh = count_type(d, 3), nl = count_type(d, 2);
        printf("case1a: %d LP, %d HB\n", nl, nh);
        for (int i = 0; i < d->n; i++)
            if (d->r[i].itp % 10 == 2 || d->r[i].itp % 10 == 3)
                printf("   %s at delta_e = %.10f deg  Ma = %.6f\n", tyname(d->r[i].itp), d->r[i].p, d->r[i].u[0]);
        f += expect(nl == 1, "exactly one fold", nl, 1);
        f += expect(nh == 2, "exactly the two Hopf points beside the fold", nh, 2);
        /* truth: tests/test_cases.py's root-finder (trim Newton along Ma, numpy eigenvalues,
         * brentq; data/known_differences.json); the kernel reaches ~4e-15 */
        static const double de[3] = {1.76334521552323, 1.7561905297274796, 1.8201540857265};
        static const double ma[3] = {4.31893353291333, 4.253180011833392, 4.07833874677934};
        static const int ty[3] = {3, 2, 3};
        int k = 0;
        for (int i = 0; i < d->n && k < 3; i++) {
            int b = d->r[i].itp % 10;
            if (b != 2 && b != 3) continue;
            f += expect(b == ty[k], "HB, LP, HB in this order", b, ty[k]);
            f += expect(relerr(d->r[i].p, de[k]) <= 1e-12, "delta_e at the root-finder's (rel 1e-12)",
                        d->r[i].p, de[k]);
            f += expect(relerr(d->r[i].u[0], ma[k]) <= 1e-12, "Ma at the root-finder's (rel 1e-12)",
                        d->r[i].u[0], ma[k]);
            k++;
        }
    } else if (!strcmp(name, "case1b")) {
        /* the low-alpha branch toward larger delta_e from the nominal level trim: no fold, no
         * Hopf point, every equilibrium unstable, UZ exactly at delta_e = 15 and 25 */
        f += expect(count_type(d, 1) + count_type(d, 2) + count_type(d, 3) == 0, "no BP, LP or HB",
                    count_type(d, 1) + count_type(d, 2) + count_type(d, 3), 0);
        f += expect(count_type(d, -4) == 2, "exactly two UZ", count_type(d, -4), 2);
        const rec *u1 = find_lab(d, -4, 1), *u2 = find_lab(d, -4, 2);
        f += expect(u1 && fabs(u1->p - 15.0) <= 1e-12, "UZ 1 at delta_e = 15", u1 ? u1->p : NAN, 15.0);
        f += expect(u2 && fabs(u2->p - 25.0) <= 1e-12, "UZ 2 at delta_e = 25", u2 ? u2->p : NAN, 25.0);
        f += expect(d->n > 0 && relerr(d->r[0].p, 12.546604844712) <= 1e-9, "start at the nominal trim",
                    d->n ? d->r[0].p : NAN, 12.546604844712);
        int nstable = 0;
        for (int i = 0; i < d->n; i++) nstable += d->r[i].stable == 1;
        f += expect(nstable == 0, "every equilibrium unstable", nstable, 0);
    }
    return f;
}

static int run_once(const abk_settings *s, const abk_solution *start, run_data *d, int repeat, abk_info *info)
{
    abk_problem prob = {&user};
    abk_callbacks cb = {.ctx = d, .point = on_point, .message = on_msg};
    int rc = 0, quiet = d->quiet;
    for (int rep = 0; rep < repeat; rep++) {
        d->n = 0;
        d->nmsg = 0;
        d->quiet = rep > 0 ? 1 : quiet;
        abk_work *w = NULL;
        rc = abk_setup(&w, &prob, s, start, &cb);
        if (rc == 0) rc = abk_solve(w);
        if (w) *info = *abk_get_info(w);
        else memset(info, 0, sizeof *info);
        abk_cleanup(w);
    }
    d->quiet = quiet;
    printf("STATUS %d (%s); points %d labels %d branches %d; solve %.3f ms\n", rc, info->message, info->npoints,
           info->nlabels, info->nbranches, 1e3 * info->solve_seconds);
    return rc;
}

/* Generic expectations on the last run. */
static int check_types(const run_data *d, const char *spec)
{
    char got[512] = "";
    size_t k = 0;
    for (int i = 0; i < d->n && k + 8 < sizeof got; i++)
        if (d->r[i].itp) k += (size_t)snprintf(got + k, sizeof got - k, "%s%d", k ? "," : "", d->r[i].itp);
    int ok = !strcmp(got, spec);
    printf("CHECK %-4s labelled types %-30s want %s\n", ok ? "ok" : "FAIL", got, spec);
    return !ok;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr,
                "usage: %s CASE [KEY=VALUE ...] [--golden FILE [--golden-rows TOL]] [--check] [--quiet] [--raw] [--repeat N]\n"
                "       [--restart LAB [KEY=VALUE ...]] [--types t1,t2,..] [--status N] [--sections N] [--msg TEXT]\n",
                argv[0]);
        return 2;
    }
    abk_settings s;
    if (set_case(argv[1], &s) != 0) {
        fprintf(stderr, "unknown case %s\n", argv[1]);
        return 2;
    }
    const char *golden = NULL, *types = NULL, *msgwant = NULL;
    double golden_rows = 0.0;   /* the row-by-row bound; 0 unless given: every row must agree */
    int check = 0, raw = 0, repeat = 1, restart = 0, want_status = 0, has_status = 0, want_sec = -1;
    int type_override = 0;
    run_data d = {0};
    abk_settings s2;
    int i = 2;
    for (; i < argc; i++) {
        if (!strcmp(argv[i], "--golden") && i + 1 < argc) golden = argv[++i];
        else if (!strcmp(argv[i], "--golden-rows") && i + 1 < argc) golden_rows = atof(argv[++i]);
        else if (!strcmp(argv[i], "--check")) check = 1;
        else if (!strcmp(argv[i], "--quiet")) d.quiet = 1;
        else if (!strcmp(argv[i], "--raw")) raw = 1;
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--types") && i + 1 < argc) types = argv[++i];
        else if (!strcmp(argv[i], "--status") && i + 1 < argc) { want_status = atoi(argv[++i]); has_status = 1; }
        else if (!strcmp(argv[i], "--sections") && i + 1 < argc) want_sec = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--msg") && i + 1 < argc) msgwant = argv[++i];
        else if (!strcmp(argv[i], "--restart") && i + 1 < argc) { restart = atoi(argv[++i]); i++; break; }
        else if (apply_override(&s, argv[i]) != 0) {
            fprintf(stderr, "bad argument %s\n", argv[i]);
            return 2;
        }
    }
    s2 = s;
    for (; i < argc; i++) {
        if (!strncmp(argv[i], "TY=", 3)) type_override = atoi(argv[i] + 3);
        else if (!strcmp(argv[i], "--types") && i + 1 < argc) types = argv[++i];
        else if (!strcmp(argv[i], "--status") && i + 1 < argc) { want_status = atoi(argv[++i]); has_status = 1; }
        else if (!strcmp(argv[i], "--sections") && i + 1 < argc) want_sec = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--quiet")) d.quiet = 1;
        else if (apply_override(&s2, argv[i]) != 0) {
            fprintf(stderr, "bad argument %s\n", argv[i]);
            return 2;
        }
    }
    if (!raw) {
        effective(&s);
        effective(&s2);
    }
    abk_info info;
    int rc = run_once(&s, NULL, &d, repeat, &info);
    int fail = 0;
    /* AUTO locates special points to about EPSS only: 1e-5 (relative to max(1,|p|)) */
    if (golden) fail |= compare_golden(&d, golden, 1e-5, golden_rows);
    if (check) fail |= check_case(argv[1], &d, rc);

    if (restart) {
        const rec *r = NULL;
        int maxbr = 0, maxlab = 0;
        for (int k = 0; k < d.n; k++) {
            if (d.r[k].lab == restart) r = &d.r[k];
            if (d.r[k].ibr > maxbr) maxbr = d.r[k].ibr;
            if (d.r[k].lab > maxlab) maxlab = d.r[k].lab;
        }
        if (!r) {
            printf("restart label %d not found\n", restart);
            free(d.r);
            return 1;
        }
        rec st = *r;
        double t0 = 0.0;
        int icp0 = st.icp0;
        abk_solution sol = {st.itp, st.ibr, st.lab, 0, 0, 1, st.ndim, &t0, st.u, st.npar, st.par,
                            1, &icp0, &st.rldot, st.udot};
        s2.start_type = type_override ? type_override : st.itp;
        s2.start_labelled = 0;
        s2.lab0 = maxlab;
        s2.ibr = s2.isw < 0 ? maxbr + 1 : st.ibr;
        s2.ibr_next = maxbr + 1;
        printf("---- restart from label %d (type %d, BR %d) ----\n", st.lab, st.itp, st.ibr);
        run_data d2 = {0};
        d2.quiet = d.quiet;
        rc = run_once(&s2, &sol, &d2, 1, &info);
        free(d.r);
        d = d2;
    }
    if (types) fail |= check_types(&d, types);
    if (has_status) fail |= expect(rc == want_status, "status", rc, want_status);
    if (want_sec >= 0) {
        int nsec = 0;
        for (int k = 0; k < d.n; k++) nsec += d.r[k].newb;
        fail |= expect(nsec == want_sec, "branch sections", nsec, want_sec);
    }
    if (msgwant) {
        int ok = strstr(info.message, msgwant) != NULL;
        printf("CHECK %-4s message contains \"%s\": %s\n", ok ? "ok" : "FAIL", msgwant, info.message);
        fail |= !ok;
    }
    free(d.r);
    printf("%s\n", fail ? "RESULT: FAIL" : "RESULT: PASS");
    return fail ? 1 : 0;
}
