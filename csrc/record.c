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
#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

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

/* ---- the record pipe: every point to a file descriptor, from C -----------
 * A caller that runs the kernel in a forked child streams each accepted point
 * to its parent.  Done here, the child runs no interpreter code per point, so
 * it touches none of the parent's pages it shares copy-on-write (each such
 * first write is a page fault and a page copy; on a 1 ms run they were a third
 * of the time).  Frame: uint32 length of what follows, the tag byte, the
 * record, in the process's byte order. */
static int write_all(int fd, const char *p, size_t n, int *err)
{
    while (n > 0) {
        ssize_t k = write(fd, p, n);
        if (k < 0) {
            if (errno == EINTR) continue;
            *err = errno;
            return -1;
        }
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

int abk_record_pipe_cb(void *ctx, const abk_point *p)
{
    abk_record_pipe *rp = ctx;
    const size_t head = sizeof(uint32_t) + 1;
    const size_t need = abk_point_record(p, NULL, 0);
    if (head + need > rp->cap) {
        size_t cap = 2 * (head + need);
        char *nb = realloc(rp->heap, cap);
        if (!nb) { rp->err = ENOMEM; return 1; }
        rp->heap = nb;
        rp->buf = nb;
        rp->cap = cap;
    }
    const uint32_t len = (uint32_t)(need + 1);
    memcpy(rp->buf, &len, sizeof len);
    rp->buf[sizeof len] = (char)rp->tag;
    abk_point_record(p, rp->buf + head, need);
    if (write_all(rp->fd, rp->buf, head + need, &rp->err) != 0) return 1;
    if (rp->stop && *rp->stop) { rp->stopped = 1; return 1; }
    return 0;
}

void abk_record_pipe_release(abk_record_pipe *rp)
{
    free(rp->heap);
    rp->heap = NULL;
    rp->buf = NULL;
    rp->cap = 0;
}
