/*
 * events.c -- messages, errors, labels, SP / STOP / UZR / UZSTOP
 * bookkeeping and point emission, shared by both continuation drivers.
 */
#include "internal.h"
#include "output.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void abk_msg(abk_work *w, int level, const char *fmt, ...)
{
    if (!w || (!w->cb.message && !w->out)) return;
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* Notes (level >= 1) go into the d. file as AUTO's "NOTE:..." lines (the writer adds
     * the tag, so texts never carry it); level-0 progress stays with the callback. */
    if (level >= 1) abk_output_note(w, w->ibr, w->ntot, buf);
    if (w->cb.message) w->cb.message(w->cb.ctx, level, w->ibr, w->ntot, buf);
}

int abk_fail(abk_work *w, int status, const char *fmt, ...)
{
    /* the first error is the cause; later ones are consequences */
    if (w->info.status < 0 && status < 0) return w->info.status;
    w->info.status = status;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(w->info.message, sizeof w->info.message, fmt, ap);
    va_end(ap);
    return status;
}

/* Default on/off of a detectable type from ILP / ISP / IPS. */
static int default_enabled(const abk_settings *s, int base)
{
    int isp = s->isp;
    switch (base) {
    case ABK_TY_LP:
    case ABK_TY_LPC:
        return s->ilp != 0;
    case ABK_TY_BP:
        return isp >= 1 && isp <= 4;
    case ABK_TY_HB:
        return (s->ips == 1 || s->ips == -1) && (isp == 1 || isp == 2 || isp == 4);
    case ABK_TY_BPC:
        return isp >= 2 && isp <= 4;
    case ABK_TY_PD:
    case ABK_TY_TR:
        return isp == 2 || isp == 4;
    default:
        return 1;   /* UZ, RG, EP, MX are always "enabled" */
    }
}

int abk_detect_enabled(const abk_work *w, int type_base)
{
    int on = default_enabled(&w->s, type_base);
    /* SP entries override: count 0 switches the type off, anything else on */
    for (int i = 0; i < w->s.nsp && i < ABK_MAXLIST; i++)
        if (w->s.sp[i].type == type_base) on = w->s.sp[i].count != 0;
    return on;
}

int abk_new_label(abk_work *w, int itp)
{
    int base = itp % 10;   /* C's % keeps the sign: -24 -> -4, 39 -> 9 */
    int count = 0;
    if (base == ABK_TY_UZ)
        count = ++w->uz_count;
    else if (base >= 0 && base < ABK_MAXTYPES)
        count = ++w->type_count[base];
    if (count > 0) {
        for (int i = 0; i < w->s.nstop && i < ABK_MAXLIST; i++)
            if (w->s.stop[i].type == base && w->s.stop[i].count == count) w->stop_requested = 1;
        for (int i = 0; i < w->s.nsp && i < ABK_MAXLIST; i++)
            if (w->s.sp[i].type == base && w->s.sp[i].count > 0 && w->s.sp[i].count == count)
                w->stop_requested = 1;
    }
    return ++w->lab;
}

void abk_uz_eval(const abk_work *w, const double *par, double *vals, int *n)
{
    int k = 0;
    for (int i = 0; i < w->s.nuzr && i < ABK_MAXLIST; i++) {
        int idx = w->s.uzr[i].index;
        if (idx < 0) idx = -idx;
        vals[k++] = (idx >= 1 && idx <= w->npar_alloc) ? par[idx - 1] - w->s.uzr[i].value : 1.0;
    }
    for (int i = 0; i < w->s.nuzstop && i < ABK_MAXLIST; i++) {
        int idx = w->s.uzstop[i].index;
        if (idx < 0) idx = -idx;
        vals[k++] = (idx >= 1 && idx <= w->npar_alloc) ? par[idx - 1] - w->s.uzstop[i].value : 1.0;
    }
    *n = k;
}

int abk_uz_param(const abk_work *w, int i)
{
    const int nuzr = w->s.nuzr < ABK_MAXLIST ? w->s.nuzr : ABK_MAXLIST;
    const int nstop = w->s.nuzstop < ABK_MAXLIST ? w->s.nuzstop : ABK_MAXLIST;
    int idx = 0;
    if (i >= 0 && i < nuzr) idx = w->s.uzr[i].index;
    else if (i >= nuzr && i < nuzr + nstop) idx = w->s.uzstop[i - nuzr].index;
    if (idx < 0) idx = -idx;
    return (idx >= 1 && idx <= w->npar_alloc) ? idx - 1 : -1;
}

int abk_uz_stops(const abk_work *w, int i)
{
    int nuzr = w->s.nuzr < ABK_MAXLIST ? w->s.nuzr : ABK_MAXLIST;
    if (i < nuzr) return w->s.uzr[i].index < 0;
    return 1;
}

int abk_emit(abk_work *w, abk_point *p)
{
    /* b. rows give LAB an I5 field after TY's I4: a label past 9999 merges the two */
    if (p->lab > ABK_MAXLAB)
        return abk_fail(w, ABK_ERR_SETTINGS,
                        "label %d is beyond %d, the widest label AUTO's b. files hold (raise NPR "
                        "or lower NMX)", p->lab, ABK_MAXLAB);
    p->ibr = w->ibr;
    p->ntot = ++w->ntot;
    w->npoints_total++;
    w->info.npoints = w->npoints_total;
    if (p->lab > 0) w->info.nlabels++;
    int rc = abk_output_point(w, p);   /* files first: they keep the point if the callback aborts */
    if (rc != ABK_OK) return rc;
    if (w->cb.point && (p->lab > 0 || !w->cb.point_cb_labelled_only) && w->cb.point(w->cb.ctx, p) != 0)
        return abk_fail(w, ABK_ERR_USER, "the point callback aborted the run at BR %d PT %d",
                        p->ibr, p->ntot);
    return ABK_OK;
}
