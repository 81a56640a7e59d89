/*
 * bploci.h -- what the two halves of the branch-point-curve driver share:
 * bploci_system.c (workspace, the extended system, Newton, evaluation of a
 * point) and cont_bploci.c (start, events, the run).  The extended system and
 * its derivation are described at the top of cont_bploci.c.
 */
#ifndef ABK_BPLOCI_H
#define ABK_BPLOCI_H

#include "loci.h"

#define BPL_NOCONV 1
#define BPL_SAFETY 1000000
#define BPL_NEV (1 + 2 * ABK_MAXLIST)   /* LP + UZ events */

typedef struct {
    double *x, *dir, *par, *ev_re, *ev_im, *uz;
    double lp;          /* fold function: d PAR(ICP(1)) / ds */
    double measure, t;
    int niter;
    void *block;
} bp_pt;

typedef struct {
    int n, m, N, np, isw, ip1, ip2, ip3, nuz;
    double *wt, *J, *r, *rp, *rm, *xw, *f, *A, *fp, *f1, *f2, *up, *parw, *sec, *evA, *evwork;
    int *ipiv, evlwork;
    bp_pt cur, B, la, lb, lt, ev[BPL_NEV];
    abk_point out;
    int icp[3];
    double rldot[3], tzero;
} bp_ws;

bp_ws *abk_bpl_alloc(abk_work *w);
void abk_bpl_free(bp_ws *ws);
void abk_bpl_copy(const bp_ws *ws, bp_pt *d, const bp_pt *s);
double abk_bpl_vdot(int n, const double *a, const double *b);
double abk_bpl_wdot(const bp_ws *ws, const double *a, const double *b);   /* arclength weights */
/* PAR with the free parameters of x (PAR(ICP(1..2 or 3))) into ws->parw */
void abk_bpl_set_par(bp_ws *ws, const double *x, const double *base);
/* F, F_u (ws->A), F_p1 (ws->fp) at (u, par) */
int abk_bpl_derivs(abk_work *w, bp_ws *ws, const double *u, double *par);
/* dR/dx (m x N) into rows 0..m-1 of ws->J */
int abk_bpl_jacobian(abk_work *w, bp_ws *ws, const double *x, const double *base);
/* Newton on R = 0 and <x - xa, d>_W = sigma: ABK_OK, BPL_NOCONV or an error */
int abk_bpl_newton(abk_work *w, bp_ws *ws, double *x, const double *base, const double *xa,
                   const double *d, double sigma, int *nit);
/* tangent (along border), eigenvalues, fold function, pvls, UZ at a converged p->x */
int abk_bpl_eval(abk_work *w, bp_ws *ws, bp_pt *p, const double *border);

#endif
