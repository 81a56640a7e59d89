/*
 * cycle_bif.c -- special points of periodic orbits: their location on a
 * step (regula falsi in the arclength, Newton started from the bracket),
 * the step that follows a located point, and branch switching at a BP of
 * cycles (ISW = -1).
 */
#include "cycle_bif.h"

#include <math.h>
#include <string.h>

/* The point at arclength st from A along A's tangent, the Newton start
 * interpolated between the bracket ends la (at sa) and lb (at sb): both lie
 * on the branch, so the predictor error shrinks with the bracket, and Newton
 * converges even next to a branch point, where the system it solves is
 * nearly singular and a tangent predictor from A is too far off.
 * Returns 0 ok, 1 failed, < 0 fatal. */
static int solve_at(bvp *B, const bvp_pt *A, double st, const bvp_pt *la, double sa,
                    const bvp_pt *lb, double sb, bvp_pt *X, int want_ev)
{
    const size_t nu = (size_t)B->ntpl * B->n;
    const double a = sb != sa ? (st - sa) / (sb - sa) : 0.0;
    memcpy(X->par, A->par, sizeof(double) * B->npa);
    for (size_t k = 0; k < nu; k++) X->u[k] = la->u[k] + a * (lb->u[k] - la->u[k]);
    for (int l = 0; l < B->np; l++) {
        const int f = B->ifree[l];
        X->par[f] = la->par[f] + a * (lb->par[f] - la->par[f]);
    }
    arc_t arc = {A->u, A->par, A->tau, st, ARC_STEP, 0};
    int nit = 0;
    int rc = bvp_newton(B, X, A, &arc, &nit);
    if (rc != 0) return rc;
    X->niter = nit;
    arc_t arc0 = {A->u, A->par, A->tau, 0.0, ARC_STEP, 0};
    return bvp_analyse_newton(B, X, A, &arc0, want_ev);
}

/* At a branch point every bordered system is singular, so the tangent that
 * bvp_analyse() solves for there is dominated by the null direction of the
 * crossing branch.  The tangent of the branch being followed comes from the
 * iterates la (at sa) and lb (at sb) that bracket the located point (at s):
 * the chord between them once they are close, else their own tangents
 * (regular there) interpolated to s.  It orients the next step and is what
 * an s. record stores for branch switching (ISW = -1). */
static void bp_tangent(bvp *B, bvp_pt *X, double s, const bvp_pt *la, double sa, const bvp_pt *lb,
                       double sb, double ds, const double *ref)
{
    const size_t nu = (size_t)B->ntpl * B->n;
    double *c = B->dx;   /* scratch of nx values, free outside Newton */
    if (fabs(sb - sa) <= 1e-3 * fabs(ds)) {
        for (size_t k = 0; k < nu; k++) c[k] = lb->u[k] - la->u[k];
        for (int l = 0; l < B->np; l++) c[nu + l] = lb->par[B->ifree[l]] - la->par[B->ifree[l]];
    } else {
        const double f = (s - sa) / (sb - sa);
        const double ga = bvp_wdot(B, la->tau, ref) < 0 ? -1.0 : 1.0;
        const double gb = bvp_wdot(B, lb->tau, ref) < 0 ? -1.0 : 1.0;
        for (int i = 0; i < B->nx; i++) c[i] = (1.0 - f) * ga * la->tau[i] + f * gb * lb->tau[i];
    }
    if (bvp_wnormalize(B, c) != 0) return;
    const double sg = bvp_wdot(B, c, ref) < 0 ? -1.0 : 1.0;
    for (int i = 0; i < B->nx; i++) X->tau[i] = sg * c[i];
    X->fn[EV_LP] = X->tau[nu];
}

static const char *event_name(int ev)
{
    return ev == EV_LP ? "LP" : ev == EV_BP ? "BP" : ev == EV_PD ? "PD" : ev == EV_TR ? "TR" : "UZ";
}

/* A UZ of a free parameter, directly: the point of the step where that
 * parameter has the UZ value, by Newton with the arclength row replaced by
 * PAR(i) = value, from the chord between A and E at the fraction where the
 * parameter reaches it (the test function is the parameter itself, linear
 * along a step to O(ds^2)).  Accepted when the point lies on this step (its
 * arclength from A within the step, loosely); else *found stays 0 and the
 * regula falsi runs.  One solve where the bracketing took four or five. */
static int locate_uz_direct(bvp *B, int ev, const bvp_pt *A, const bvp_pt *E, double ds, int *found)
{
    const int idx = abk_uz_param(B->w, ev - EV_UZ0);
    const int l = idx >= 0 ? bvp_slot(B, idx) : -1;
    const double va = A->fn[ev], vb = E->fn[ev];
    if (l < 0 || !isfinite(va) || !isfinite(vb) || va == vb) return 0;
    const size_t nu = (size_t)B->ntpl * B->n;
    const double a = va / (va - vb), value = A->par[idx] - va;
    bvp_pt *X = &B->keep;
    memcpy(X->par, A->par, sizeof(double) * B->npa);
    for (size_t k = 0; k < nu; k++) X->u[k] = A->u[k] + a * (E->u[k] - A->u[k]);
    for (int j = 0; j < B->np; j++) {
        const int f = B->ifree[j];
        X->par[f] = A->par[f] + a * (E->par[f] - A->par[f]);
    }
    X->par[idx] = value;
    arc_t fix = {A->u, A->par, A->tau, value - A->par[idx], ARC_FIXP, l};
    int nit = 0;
    int rc = bvp_newton(B, X, A, &fix, &nit);
    if (rc != 0) return rc < 0 ? rc : 0;
    arc_t arc0 = {A->u, A->par, A->tau, 0.0, ARC_STEP, 0};
    const double s = bvp_arclength(B, X->u, X->par, &arc0);
    if (!(s / ds >= -0.05 && s / ds <= 1.05)) return 0;
    X->niter = nit;
    rc = bvp_analyse(B, X, &arc0, B->isp != 0);
    if (rc != 0) return rc < 0 ? rc : 0;
    bvp_pt_copy(B, &B->trial, X);
    B->loc_s = s;
    B->loc_direct = 1;
    *found = 1;
    return 0;
}

/* Locate event ev between A (s = 0) and E (s = ds, the step's result).
 * On success (*found = 1) B->trial holds the located point.
 *
 * Bracketing (Anderson-Bjorck regula falsi) in the arclength s from A.
 * The zero is known to EPSS relative to the step once two iterates
 * straddle it that closely; one secant step between them then lands far
 * inside that.  The test function itself must also have come down to
 * an absolute floor (a 1e-11 fraction of its values at the ends): a
 * relative criterion alone leaves a UZ at PAR = 0 at 1e-5 when the step is
 * long. */
int bvp_locate(bvp *B, int ev, const bvp_pt *A, const bvp_pt *E, double ds, int *found)
{
    const abk_settings *s = B->s;
    *found = 0;
    B->loc_direct = 0;
    if (ev >= EV_UZ0) {
        int rc = locate_uz_direct(B, ev, A, E, ds, found);
        if (rc < 0 || *found) return rc;
    }
    const double ref = (ev == EV_BP) ? fmax(A->bp_log, E->bp_log) : 0.0;
    const double va = bvp_event_value(A, ev, ref), vb = bvp_event_value(E, ev, ref);
    if (!isfinite(va) || !isfinite(vb)) return 0;
    /* only PD and TR are functions of the multipliers; for the other events
     * the multipliers are computed at the located point alone (below), from
     * the factorisation its analysis left in B->S */
    const int ev_each = (ev == EV_PD || ev == EV_TR) && B->isp != 0;
    const double scale = fmax(fabs(va), fabs(vb));
    const double ffloor = 1e-11 * scale;
    const double tol = s->epss * fabs(ds);
    abk_bracket br;
    abk_bracket_init(&br, 0.0, va, ds, vb);
    bvp_pt_copy(B, &B->la, A);
    bvp_pt_copy(B, &B->lb, E);
    double sa = 0.0, sb = ds;
    double sprev = NAN, vprev = NAN, v = NAN, best = INFINITY;
    int conv = 0, have = 0, failed = 0, stalls = 0, lp_stalls = 0;
    const int itmx = (s->itmx > 0 ? s->itmx : 1) + 4;
    for (int it = 0; it < itmx && !conv; it++) {
        const double best_it = best;
        double st = abk_bracket_next(&br);
        int rc = solve_at(B, A, st, &B->la, sa, &B->lb, sb, &B->trial, ev_each);
        if (rc > 0) {   /* try the middle of the bracket once */
            st = 0.5 * (br.a + br.b);
            rc = solve_at(B, A, st, &B->la, sa, &B->lb, sb, &B->trial, ev_each);
        }
        if (rc < 0) return rc;
        if (rc > 0) { failed = 1; break; }
        v = bvp_event_value(&B->trial, ev, ref);
        if (!isfinite(v)) break;
        if (fabs(v) < best) {
            best = fabs(v);
            bvp_pt_copy(B, &B->keep, &B->trial);
            B->loc_s = st;
            have = 1;
        }
        if (v == 0.0) { conv = 1; break; }
        /* LP: two iterations in a row without a factor 10 on the value, and it is at
         * its noise (the parameter component of the tangent along a flat stretch):
         * the arclength is as good as it gets (and the point is rejected below when
         * the value never came down at all).  A BP's determinant is smooth: its
         * location goes on (bpc's BP to 1e-9 of the closed form). */
        if (ev == EV_LP) {
            lp_stalls = best > 0.1 * best_it ? lp_stalls + 1 : 0;
            if (lp_stalls >= 2 && it >= 2) { conv = 1; break; }
        }
        abk_bracket_update(&br, st, v);
        if (br.side == 1) { bvp_pt_copy(B, &B->lb, &B->trial); sb = st; }
        else { bvp_pt_copy(B, &B->la, &B->trial); sa = st; }
        const int straddle = isfinite(vprev) && (v > 0) != (vprev > 0) && fabs(st - sprev) <= tol;
        if (straddle || fabs(br.b - br.a) <= tol) {
            const double s0 = straddle ? sprev : (br.side == 1 ? br.a : br.b);
            const double v0 = straddle ? vprev : (br.side == 1 ? br.fa : br.fb);
            double ss = st - v * (st - s0) / (v - v0);
            if (!(ss > fmin(sa, sb) && ss < fmax(sa, sb))) ss = 0.5 * (sa + sb);
            const double best_before = best;
            rc = solve_at(B, A, ss, &B->la, sa, &B->lb, sb, &B->trial, ev_each);
            if (rc < 0) return rc;
            if (rc == 0) {
                const double vs = bvp_event_value(&B->trial, ev, ref);
                if (isfinite(vs) && fabs(vs) <= best) {
                    best = fabs(vs);
                    bvp_pt_copy(B, &B->keep, &B->trial);
                    B->loc_s = ss;
                }
                if (isfinite(vs) && vs != 0.0) {   /* the secant point narrows the bracket too */
                    abk_bracket_update(&br, ss, vs);
                    if (br.side == 1) { bvp_pt_copy(B, &B->lb, &B->trial); sb = ss; }
                    else { bvp_pt_copy(B, &B->la, &B->trial); sa = ss; }
                }
            }
            /* LP and BP are located in the arclength, to EPSS, as AUTO does:
             * near a homoclinic end their test functions (a tangent component,
             * a determinant) are noise far above any floor on the value.  PD,
             * TR (smooth functions of the multipliers) and UZ go on to the
             * floor: there it costs an iteration or two and buys digits -- unless
             * two secants in a row across a bracket this tight gain less than a
             * factor 10 on the value: then the value is at its own noise
             * (multipliers of a long orbit), and more iterations only shuffle
             * the digits. */
            stalls = best > 0.1 * best_before ? stalls + 1 : 0;
            if (ev == EV_LP || ev == EV_BP || best <= ffloor || stalls >= 2 ||
                fabs(sb - sa) <= 1e-13 * fabs(ds))
                conv = 1;
            st = ss;
            v = NAN;
        }
        sprev = st;
        vprev = v;
    }
    if (!have) {
        abk_msg(B->w, 1, "Location of special point failed (no convergence)");
        if (ev != EV_BP) return 0;
        /* a BP crossing is real whatever the locator did: report it at the
         * step's converged end (the start of the step is already out) */
        bvp_pt_copy(B, &B->keep, E);
        B->loc_s = ds;
    }
    bvp_pt_copy(B, &B->trial, &B->keep);
    v = bvp_event_value(&B->trial, ev, ref);
    if (!ev_each && B->isp != 0) {
        /* the factorisation in B->S is the last solve's: redo the best point's */
        arc_t arc0 = {A->u, A->par, A->tau, 0.0, ARC_STEP, 0};
        int rc = bvp_analyse(B, &B->trial, &arc0, 1);
        if (rc < 0) return rc;
        v = bvp_event_value(&B->trial, ev, ref);
    }
    /* a genuine zero: at the located point the function really vanishes on
     * the scale of the bracket (a sign flip through a pole or a jump, e.g.
     * spurious BPs, overflowed multipliers or mesh noise, does not) */
    if (ev < EV_UZ0) {
        const double rel = fmin(0.1, fmax(1e-6, 100.0 * s->epss));
        int ok = (failed || !conv) && ev == EV_BP ? 1 : fabs(v) <= rel * scale;
        if (ev == EV_PD || ev == EV_TR) ok = ok && fabs(v) <= 0.05;
        if (ev == EV_BP && ok && B->trial.have_ev && B->trial.ev_bad) {
            /* the mesh does not resolve this orbit (its multipliers miss the
             * trivial +1 or Liouville's product): the collocation determinant
             * then changes sign for the discretisation, not for the orbit
             * (ab's long orbits at NTST 20, a planar system, which has no BP
             * of cycles) */
            abk_msg(B->w, 1, "Possible special point (BP test function changes sign where the mesh "
                    "does not resolve the orbit's multipliers: rejected)");
            return 0;
        }
        if (ev == EV_BP && ok && B->trial.have_ev) {
            /* a BP of cycles has a second multiplier at +1 (looser when the
             * location did not converge and the point is only near it) */
            const double lim = conv ? BVP_EV_TOL : 4.0 * BVP_EV_TOL;
            int near1 = 0;
            for (int k = 1; k < B->n; k++)
                if (B->trial.ev_log[k] < 700.0 &&
                    hypot(B->trial.ev_re[k] - 1.0, B->trial.ev_im[k]) <= lim)
                    near1 = 1;
            ok = near1;
        }
        if (!ok) {
            abk_msg(B->w, 1, "Possible special point (%s test function does not vanish at the "
                    "located point: rejected)", event_name(ev));
            return 0;
        }
        if (ev == EV_BP) bp_tangent(B, &B->trial, B->loc_s, &B->la, sa, &B->lb, sb, ds, A->tau);
        if (failed || !have)
            abk_msg(B->w, 1, "Location of %s failed (no convergence): reported at the nearest "
                    "converged point", event_name(ev));
        else if (!conv)
            abk_msg(B->w, 1, "Location of special point did not converge in ITMX steps");
    }
    *found = 1;
    return 0;
}

/* The step after a located point is adapted, as AUTO does, by the Newton
 * iterations of the last solve that reached it; AUTO reaches it from the
 * step's end E, predicting along its direction vector there, which is the
 * secant of the step A -> E.  Our locator converges from far closer
 * predictors (1 iteration), so that count is measured by one such solve (in
 * B->keep, free here); the located point itself is not changed.  *niter is
 * left as it is when the solve fails. */
int bvp_location_iterations(bvp *B, const bvp_pt *A, const bvp_pt *E, double ds_back, int *niter)
{
    const size_t nu = (size_t)B->ntpl * B->n;
    bvp_pt *X = &B->keep;
    double *sec = X->tau;
    for (size_t k = 0; k < nu; k++) sec[k] = E->u[k] - A->u[k];
    for (int l = 0; l < B->np; l++) sec[nu + l] = E->par[B->ifree[l]] - A->par[B->ifree[l]];
    if (bvp_wnormalize(B, sec) != 0) return 0;
    memcpy(X->par, E->par, sizeof(double) * B->npa);
    for (size_t k = 0; k < nu; k++) X->u[k] = E->u[k] + ds_back * sec[k];
    for (int l = 0; l < B->np; l++) X->par[B->ifree[l]] += ds_back * sec[nu + l];
    arc_t arc = {E->u, E->par, sec, ds_back, ARC_STEP, 0};
    int nit = 0;
    int rc = bvp_newton(B, X, E, &arc, &nit);
    if (rc < 0) return rc;
    if (rc == 0) *niter = nit;
    return 0;
}

/* Branch switching at a BP of cycles (ISW = -1).  There the collocation
 * system without its arclength row (collocation, periodicity, phase) has a
 * two-dimensional null space, spanned by the tangent t1 of the family the
 * BP was found on (the record's direction) and the tangent t2 of the
 * crossing family.  Bordered by t1 the system is singular with null vector
 * t2 (orthogonal to t1 in the arclength inner product), so one solve with a
 * generic right-hand side returns t2 amplified far above everything else;
 * the t1 part left over is projected out.  The first step goes along t2
 * from the BP orbit, on the hyperplane normal to t2. */
int bvp_start_from_bpc(bvp *B, const abk_solution *st, int rn, int rm, const double *rtm)
{
    abk_work *w = B->w;
    bvp_pt *X = &B->cur;
    const int n = B->n;
    if (!(X->par[10] > 0.0))
        return abk_fail(w, ABK_ERR_START, "the periodic record (label %d) has period PAR(11) = %g",
                        st->lab, X->par[10]);
    bvp_take_solution(B, rn, rm, rtm, st->u, X->u);
    double *t1 = B->keep.tau;
    if (!bvp_record_direction(B, st, rn, rm, rtm, t1))
        return abk_fail(w, ABK_ERR_START,
                        "branch switching at the BP of cycles (label %d) needs the record's branch "
                        "direction for PAR(%d) and PAR(%d)", st->lab, B->ifree[0] + 1, B->ifree[1] + 1);
    int rc = bvp_eval_upold(B, X);
    if (rc != 0) {
        if (bvp_user_error(B, rc) == 1) rc = abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        return rc;
    }
    arc_t arc = {X->u, X->par, t1, 0.0, ARC_STEP, 0};
    rc = bvp_build(B, X->u, X->par, X->u, X->upold, &arc, 1);
    if (rc != 0) {
        if (bvp_user_error(B, rc) == 1) rc = abk_fail(w, ABK_ERR_NONFINITE, "%s", B->nf_msg);
        return rc;
    }
    rc = abk_bsys_factor(B->S, 1);
    if (rc < 0) return abk_fail(w, ABK_ERR_LAPACK, "LAPACK argument error in the BVP solver");
    if (rc > 0)
        return abk_fail(w, ABK_ERR_START, "the collocation system is exactly singular at the BP of "
                        "cycles (label %d): no switching direction", st->lab);
    /* a fixed, generic right-hand side (no structure that could be orthogonal
     * to the left null vector) */
    const size_t nrc = (size_t)B->N * B->nr;
    for (size_t k = 0; k < nrc; k++) B->res[k] = sin(1.0 + 0.754877666 * (double)k);
    for (int c = 0; c < n; c++) B->rbc[c] = cos(0.5 + 1.324717957 * c);
    double rb[BVP_NP] = {0.6180339887, -0.4142135624};
    if (abk_bsys_solve(B->S, B->res, B->rbc, rb, X->tau) != 0)
        return abk_fail(w, ABK_ERR_LAPACK, "LAPACK failure in the BVP solver");
    const double c11 = bvp_wdot(B, t1, t1);
    const double c12 = c11 > 0.0 ? bvp_wdot(B, X->tau, t1) / c11 : 0.0;
    for (int i = 0; i < B->nx; i++) X->tau[i] -= c12 * t1[i];
    if (bvp_wnormalize(B, X->tau) != 0)
        return abk_fail(w, ABK_ERR_START, "no switching direction at the BP of cycles (label %d)",
                        st->lab);
    /* the sign: the largest component positive */
    int kmax = 0;
    for (int i = 1; i < B->nx; i++)
        if (fabs(X->tau[i]) > fabs(X->tau[kmax]) * (1.0 + 1e-9)) kmax = i;
    if (X->tau[kmax] < 0)
        for (int i = 0; i < B->nx; i++) X->tau[i] = -X->tau[i];
    X->bp_sign = B->S->sdet_sign;
    X->bp_log = B->S->sdet_log;
    for (int e = 0; e < BVP_MAXEV; e++) X->fn[e] = NAN;
    /* the fold function has no sign at the start (t2 often has no parameter
     * part at all): the first comparison must not see a fold */
    X->fn[EV_LP] = NAN;
    X->fn[EV_BP] = bvp_bp_value(X, 0.0);
    X->have_ev = 0;
    X->stable = -1;
    X->nins = 0;
    X->ev_bad = 0;
    X->tr_angle = NAN;
    X->niter = 0;
    if (B->isp != 0) bvp_multipliers(B, X);   /* from the factorisation of X's own system */
    double uz[2 * ABK_MAXLIST];
    int nuz = 0;
    abk_uz_eval(w, X->par, uz, &nuz);
    for (int i = 0; i < nuz && i < 2 * ABK_MAXLIST; i++) X->fn[EV_UZ0 + i] = uz[i];
    return ABK_OK;
}

