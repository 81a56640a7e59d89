/*
 * record.c -- one accepted point as a flat byte record (abk_point_record).
 *
 * For a caller that moves points to another process (the Python driver runs the
 * kernel in a forked child and streams every point to the parent): building the
 * record here, in one call, keeps the per-point cost inside the solve to a few
 * memcpy's instead of dozens of field reads from Python.  The layout is private
 * to this file and to its one reader (engine/kernel.py, point_from_record), both
 * in the same process image's byte order:
 *
 *   the abk_point struct itself (its pointers are meaningless to the reader),
 *   ABK_RECORD_NARRAYS int32 element counts (0 for a NULL pointer), then
 *   the arrays in that order: t, u, par, icp (int32), rldot, udot, umax, umin,
 *   ev_re, ev_im, ev_logabs (doubles).
 */
#include "internal.h"
#include <stdint.h>
#include <string.h>

size_t abk_point_record(const abk_point *p, void *buf, size_t cap)
{
    const int nu = p->ntpl * p->ndim;
    const void *src[ABK_RECORD_NARRAYS] = {
        p->t, p->u, p->par, p->icp, p->rldot, p->udot, p->umax, p->umin,
        p->ev_re, p->ev_im, p->ev_logabs};
    const int count[ABK_RECORD_NARRAYS] = {
        p->ntpl, nu, p->npar, p->nfpr, p->nfpr, nu, p->ndim, p->ndim,
        p->nev, p->nev, p->nev};
    int32_t n[ABK_RECORD_NARRAYS];
    size_t need = sizeof *p + sizeof n;
    for (int k = 0; k < ABK_RECORD_NARRAYS; k++) {
        n[k] = (src[k] != NULL && count[k] > 0) ? count[k] : 0;
        need += (size_t)n[k] * (k == 3 ? sizeof(int) : sizeof(double));
    }
    if (need > cap || buf == NULL) return need;
    char *out = buf;
    memcpy(out, p, sizeof *p);
    out += sizeof *p;
    memcpy(out, n, sizeof n);
    out += sizeof n;
    for (int k = 0; k < ABK_RECORD_NARRAYS; k++) {
        size_t bytes = (size_t)n[k] * (k == 3 ? sizeof(int) : sizeof(double));
        if (bytes) memcpy(out, src[k], bytes);
        out += bytes;
    }
    return need;
}
