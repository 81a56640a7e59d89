/*
 * stepctl.c -- step-size rules and the bracketing root finder shared by the
 * continuation drivers.
 *
 * The adaptation factors reproduce what AUTO-07p 0.9.2 does, as measured
 * from its diagnostics (d.ab.1, d.lor.1, d.pf, d.ab.2, and runs of ab with
 * ITNW = 3..12): one Newton iteration doubles the step, two multiply it by
 * 1.5, three by 1.1 when ITNW >= 6, needing ITNW iterations halves it, and
 * anything in between keeps it.
 */
#include "internal.h"

#include <math.h>

double abk_clamp_ds(const abk_settings *s, double ds)
{
    double a = fabs(ds);
    double sg = ds < 0 ? -1.0 : 1.0;
    if (a > s->dsmax) a = s->dsmax;
    if (a < s->dsmin) a = s->dsmin;
    return sg * a;
}

double abk_adapt_ds(const abk_settings *s, double ds, int nit)
{
    int itnw = s->itnw < 3 ? 3 : s->itnw;
    double fac;
    if (nit <= 1)
        fac = 2.0;
    else if (nit == 2)
        fac = 1.5;
    else if (nit >= itnw)
        fac = 0.5;
    else if (nit == 3 && itnw >= 6)
        fac = 1.1;
    else
        fac = 1.0;
    return abk_clamp_ds(s, ds * fac);
}

void abk_bracket_init(abk_bracket *br, double a, double fa, double b, double fb)
{
    br->a = a;
    br->fa = fa;
    br->b = b;
    br->fb = fb;
    br->side = 0;
}

double abk_bracket_next(const abk_bracket *br)
{
    double den = br->fb - br->fa;
    double t;
    if (den == 0.0 || !isfinite(den))
        t = 0.5 * (br->a + br->b);
    else
        t = (br->a * br->fb - br->b * br->fa) / den;
    /* keep strictly inside the bracket, so every evaluation shrinks it */
    double lo = br->a < br->b ? br->a : br->b;
    double hi = br->a < br->b ? br->b : br->a;
    double margin = 1e-10 * (hi - lo);
    if (!(t > lo + margin)) t = lo + margin;
    if (!(t < hi - margin)) t = hi - margin;
    return t;
}

void abk_bracket_update(abk_bracket *br, double t, double ft)
{
    /* Anderson-Bjorck: when the same end is replaced twice in a row, the
     * retained end's value is scaled by 1 - f_new / f_old (halved if that
     * is not positive), which restores superlinear convergence */
    if ((ft > 0) == (br->fb > 0)) {
        if (br->side == 1) {
            double m = br->fb != 0.0 ? 1.0 - ft / br->fb : 0.5;
            br->fa *= m > 0.0 ? m : 0.5;
        }
        br->b = t;
        br->fb = ft;
        br->side = 1;
    } else {
        if (br->side == -1) {
            double m = br->fa != 0.0 ? 1.0 - ft / br->fa : 0.5;
            br->fb *= m > 0.0 ? m : 0.5;
        }
        br->a = t;
        br->fa = ft;
        br->side = -1;
    }
}
