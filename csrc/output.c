/*
 * output.c -- the kernel's b./s./d. writer: formats and streams what the
 * caller's abk_output describes, byte for byte as src/abhv_auto/io.py
 * (BWriter, SWriter, DWriter) writes it.  Python decides the layout (header
 * text, columns, flags); this file only turns numbers into Fortran fields.
 * All FILE* handling of the kernel lives here.
 */
#include "output.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct abk_out {
    abk_output o;              /* copy; the string members point into `text` */
    char *text;                /* b_header, b_titles, d_title back to back */
    FILE *b, *s, *d;
    const char *b_path, *s_path, *d_path; /* into `text` too, for messages */
    int sections;              /* b. sections started */
    int dblocks;               /* d. point blocks written */
    int write_failed;
};

/* ---- Fortran number fields -------------------------------------------- */

/* Mantissa digits and decimal exponent of x (finite, any sign) rounded to
 * digits+1 significant digits, exactly as printf("%.*E") rounds (to nearest
 * on the exact binary value).  The fast path scales in long double (64-bit
 * mantissa: the scaled value is off by less than 1e-6) and is taken only
 * when the result is unambiguous -- more than 1e-4 away from a rounding tie,
 * the digit count confirmed; everything else goes through snprintf.  digits <= 12.
 * mant receives "d.ddd" (no sign); returns the exponent. */
static int es_digits(double x, int digits, char *mant)
{
    static const long double p10[] = {1e0L, 1e1L, 1e2L, 1e3L, 1e4L, 1e5L, 1e6L, 1e7L, 1e8L,
                                      1e9L, 1e10L, 1e11L, 1e12L, 1e13L};
    double ax = fabs(x);
    if (ax != 0.0 && ax >= 1e-280 && ax <= 1e280 && digits <= 12) {
        int e = (int)floor(log10(ax));
        int k = digits - e;   /* scale so that y has digits+1 integer digits */
        long double y = (long double)ax;
        if (k > 0)
            y *= k <= 13 ? p10[k] : powl(10.0L, (long double)k);
        else if (k < 0)
            y /= -k <= 13 ? p10[-k] : powl(10.0L, (long double)-k);
        long double fl = floorl(y), fr = y - fl;
        if (fabsl(fr - 0.5L) > 1e-4L) {   /* far from a tie: floor/round are certain */
            unsigned long long n = (unsigned long long)fl + (fr > 0.5L ? 1u : 0u);
            unsigned long long lo = (unsigned long long)p10[digits];
            if (n >= lo && n < lo * 10u) {
                char d[24];
                for (int i = digits; i >= 0; i--) {
                    d[i] = (char)('0' + n % 10u);
                    n /= 10u;
                }
                mant[0] = d[0];
                mant[1] = '.';
                memcpy(mant + 2, d + 1, (size_t)digits);
                mant[digits + 2] = '\0';
                return e;
            }
        }
    }
    char m[48];
    snprintf(m, sizeof m, "%.*E", digits, ax);
    char *p = strchr(m, 'E');
    int e = p ? atoi(p + 1) : 0;
    if (p) *p = '\0';
    strcpy(mant, m);
    return e;
}

/* Fortran ESw.d[Ee] as io.fortran_es: exp_digits 0 is gfortran's default
 * (two digits, 'E' dropped beyond +-99); NaN/Infinity spelled as gfortran;
 * too wide -> w stars.  buf holds at least width + 1 bytes, width <= 40. */
static void es_field(char *buf, double x, int width, int digits, int exp_digits)
{
    char s[64];
    int len;
    if (isnan(x)) {
        len = snprintf(s, sizeof s, "NaN");
    } else if (isinf(x)) {
        len = snprintf(s, sizeof s, "%s%s", x < 0 ? "-" : "", width >= 9 ? "Infinity" : "Inf");
    } else {
        char *q = s;
        if (signbit(x)) *q++ = '-';   /* -0.0 prints '-0.000E+00' as Python's '%E' does */
        int ex = es_digits(x, digits, q);
        q += strlen(q);
        int ae = ex < 0 ? -ex : ex;
        int nd = exp_digits > 0 ? exp_digits : 2;
        if (exp_digits > 0 || ae <= 99) *q++ = 'E';
        *q++ = ex < 0 ? '-' : '+';
        char dig[12];
        int n = 0;
        do {
            dig[n++] = (char)('0' + ae % 10);
            ae /= 10;
        } while (ae);
        while (n < nd) dig[n++] = '0';
        while (n) *q++ = dig[--n];
        *q = '\0';
        len = (int)(q - s);
    }
    if (len > width) {
        memset(buf, '*', (size_t)width);
    } else {
        memset(buf, ' ', (size_t)(width - len));
        memcpy(buf + (width - len), s, (size_t)len);
    }
    buf[width] = '\0';
}

static void put_es(FILE *f, double x, int width, int digits, int exp_digits)
{
    char buf[80];
    es_field(buf, x, width, digits, exp_digits);
    fputs(buf, f);
}

static void put_es19(FILE *f, double x) { put_es(f, x, 19, 10, 3); }

/* AUTO's (4X,7ES19.10E3) lines of n values. */
static void real_lines(FILE *f, const double *v, int n)
{
    for (int i = 0; i < n; i += 7) {
        fputs("    ", f);
        for (int k = i; k < n && k < i + 7; k++) put_es19(f, v[k]);
        fputc('\n', f);
    }
}

/* AUTO's printed point number mod(NTOT-1, 9999)+1 (Python's non-negative %). */
static int point_number(int ntot)
{
    int r = (ntot - 1) % 9999;
    if (r < 0) r += 9999;
    return r + 1;
}

/* ---- opening and closing ----------------------------------------------- */

static int open_one(abk_work *w, FILE **f, const char *path, const char *which)
{
    if (!path) return ABK_OK;
    *f = fopen(path, "w");
    if (!*f)
        return abk_fail(w, ABK_ERR_IO, "cannot open the %s file '%s' for writing: %s", which, path,
                        strerror(errno));
    return ABK_OK;
}

int abk_output_open(abk_work *w)
{
    const abk_output *o = w->cb.output;
    if (!o) return ABK_OK;
    if (o->ncols < 0 || o->ncols > ABK_MAXCOLS)
        return abk_fail(w, ABK_ERR_SETTINGS, "output: %d b. columns (at most %d)", o->ncols, ABK_MAXCOLS);
    for (int i = 0; i < o->ncols; i++)
        if (o->col_kind[i] < ABK_COL_PAR || o->col_kind[i] > ABK_COL_U ||
            (o->col_kind[i] != ABK_COL_MEASURE && o->col_index[i] < 1))
            return abk_fail(w, ABK_ERR_SETTINGS, "output: column %d has kind %d index %d", i + 1,
                            o->col_kind[i], o->col_index[i]);
    if (o->npar < 0) return abk_fail(w, ABK_ERR_SETTINGS, "output: NPAR = %d", o->npar);

    struct abk_out *out = calloc(1, sizeof *out);
    if (!out) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the output state");
    w->out = out;
    out->o = *o;
    const char *src[6] = {o->b_header, o->b_titles, o->d_title, o->b_path, o->s_path, o->d_path};
    size_t total = 0;
    for (int i = 0; i < 6; i++) total += (src[i] ? strlen(src[i]) : 0) + 1;
    out->text = malloc(total);
    if (!out->text) return abk_fail(w, ABK_ERR_NOMEM, "out of memory for the output headers");
    const char *dst[6];
    char *q = out->text;
    for (int i = 0; i < 6; i++) {
        size_t n = src[i] ? strlen(src[i]) : 0;
        if (n) memcpy(q, src[i], n);
        q[n] = '\0';
        dst[i] = src[i] ? q : NULL;
        q += n + 1;
    }
    out->o.b_header = dst[0] ? dst[0] : "";
    out->o.b_titles = dst[1] ? dst[1] : "";
    out->o.d_title = dst[2] ? dst[2] : "\n";
    out->b_path = dst[3];
    out->s_path = dst[4];
    out->d_path = dst[5];
    out->o.b_path = out->o.s_path = out->o.d_path = NULL;

    int rc = open_one(w, &out->b, out->b_path, "b.");
    if (rc == ABK_OK) rc = open_one(w, &out->s, out->s_path, "s.");
    if (rc == ABK_OK) rc = open_one(w, &out->d, out->d_path, "d.");
    return rc;
}

void abk_output_close(abk_work *w)
{
    struct abk_out *out = w ? w->out : NULL;
    if (!out) return;
    if (out->b) fclose(out->b);
    if (out->s) fclose(out->s);
    if (out->d) fclose(out->d);
    free(out->text);
    free(out);
    w->out = NULL;
}

/* ---- rows ---------------------------------------------------------------- */

/* The b./screen column values of a point (io._Columns.values). */
static void column_values(const abk_output *o, const abk_point *p, double *v)
{
    for (int i = 0; i < o->ncols; i++) {
        int k = o->col_index[i];
        switch (o->col_kind[i]) {
        case ABK_COL_PAR:
            v[i] = (k - 1 < p->npar && p->par) ? p->par[k - 1] : NAN;
            break;
        case ABK_COL_U:
            v[i] = (k - 1 < p->ndim && p->umax) ? p->umax[k - 1] : NAN;
            break;
        default:
            v[i] = p->measure;
        }
    }
}

static int printed_pt(const abk_output *o, const abk_point *p)
{
    int n = point_number(p->ntot);
    return (o->show_stability && p->stable > 0) ? -n : n;   /* Point.pt_signed */
}

static int printed_br(const abk_output *o, const abk_point *p)
{
    int br = abs(p->ibr);
    return o->negate_br ? -br : br;
}

static void write_b_row(struct abk_out *out, const abk_point *p, const double *v)
{
    const abk_output *o = &out->o;
    FILE *f = out->b;
    if (out->sections == 0 || p->new_branch) {
        fputs(out->sections == 0 ? o->b_header : o->b_titles, f);
        out->sections++;
    }
    fprintf(f, "%4d%6d%4d%5d", printed_br(o, p), printed_pt(o, p), p->itp, p->lab);
    for (int i = 0; i < o->ncols; i++) put_es19(f, v[i]);
    fputc('\n', f);
}

/* ---- s. records (Solution.from_point + io.format_solution) -------------- */

static int wants_direction(int itp, int iis)
{
    int base = itp % 10;   /* Fortran MOD: sign of itp */
    if (iis <= 0) return 0;
    if (iis == 1) return base == 1 || base == 5 || base == 6 || base == 7 || base == 8;
    if (iis == 2) return base != 0 && base != 4;
    return 1;
}

/* The s. header's 16 integers of a point (io.format_solution); returns `direction`. */
static int s_header(const abk_output *o, const abk_point *p, long h[16])
{
    int ndim = p->ndim, ntpl = p->ntpl > 0 ? p->ntpl : 1, npar = o->npar;
    int nfpr = p->nfpr > 0 && p->icp ? p->nfpr : 0;
    int direction = wants_direction(p->itp, o->iis) && nfpr > 0 && p->rldot && p->udot;
    int ntst, ncol;
    if (o->ae) {
        ntst = direction ? 1 : 0;
        ncol = 0;
    } else {
        ntst = p->ntst;
        ncol = p->ncol;
        if (ntst == 0) direction = 0;
    }
    long nrowpr = (long)(ndim / 7 + 1) * ntpl + (npar + 6) / 7;
    if (direction) nrowpr += (nfpr + 19) / 20 + (nfpr + 6) / 7 + (long)((ndim + 6) / 7) * ntpl;
    const long v[16] = {abs(p->ibr), point_number(p->ntot), p->itp, p->lab, nfpr, o->isw, ntpl,
                        ndim + 1, nrowpr, ntst, ncol, npar, o->npari, o->ndimu, p->ips, 0};
    memcpy(h, v, sizeof v);
    return direction;
}

/* The fixed-width integer fields (io.S_HEADER_FIELDS, io.B_ROW_FIELDS): readers split on
 * blanks, so every field but a line's first holds at most width - 1 characters. */
static const char *const s_names[16] = {"IBR", "NTOT", "ITP", "LAB", "NFPR", "ISW", "NTPL",
                                        "NAR", "NROWPR", "NTST", "NCOL", "NPAR", "NPARI",
                                        "NDIM", "IPS", "IPRIV"};
static const int s_widths[16] = {6, 6, 6, 6, 6, 6, 8, 6, 8, 5, 5, 5, 5, 5, 5, 5};
static const char *const b_names[4] = {"BR", "PT", "TY", "LAB"};
static const int b_widths[4] = {4, 6, 4, 5};

static int fits(long v, int width, int first)
{
    char t[32];
    int n = snprintf(t, sizeof t, "%ld", v);
    return n <= (first ? width : width - 1);
}

static long max_of(int width, int first)
{
    long m = 1;
    for (int i = 0; i < (first ? width : width - 1); i++) m *= 10;
    return m - 1;
}

/* Refuse a point whose b. row, d. block or s. header would not read back, before
 * anything of it is written (ABK_ERR_SETTINGS: the files hold every point before). */
static int check_widths(abk_work *w, const abk_output *o, const abk_point *p)
{
    long b[4] = {printed_br(o, p), printed_pt(o, p), p->itp, p->lab};
    for (int i = 0; i < 4; i++)
        if (!fits(b[i], b_widths[i], i == 0))
            return abk_fail(w, ABK_ERR_SETTINGS, "b. row: %s = %ld does not fit its %d-column "
                            "field (at most %ld); the point is not written, the files hold "
                            "everything before it", b_names[i], b[i], b_widths[i],
                            max_of(b_widths[i], i == 0));
    if (p->lab > 0 && w->out->s) {
        long h[16];
        s_header(o, p, h);
        for (int i = 0; i < 16; i++)
            if (!fits(h[i], s_widths[i], i == 0))
                return abk_fail(w, ABK_ERR_SETTINGS, "s. record (label %d): %s = %ld does not "
                                "fit its %d-column field (at most %ld); the record is not "
                                "written, the files hold everything before it", p->lab,
                                s_names[i], h[i], s_widths[i], max_of(s_widths[i], i == 0));
    }
    return ABK_OK;
}

static void write_s_record(struct abk_out *out, const abk_point *p)
{
    const abk_output *o = &out->o;
    FILE *f = out->s;
    int ndim = p->ndim, ntpl = p->ntpl > 0 ? p->ntpl : 1, npar = o->npar;
    int nfpr = p->nfpr > 0 && p->icp ? p->nfpr : 0;
    long h[16];
    int direction = s_header(o, p, h);
    fprintf(f, "%6ld%6ld%6ld%6ld%6ld%6ld%8ld%6ld%8ld%5ld%5ld%5ld%5ld%5ld%5ld%5ld\n", h[0], h[1],
            h[2], h[3], h[4], h[5], h[6], h[7], h[8], h[9], h[10], h[11], h[12], h[13], h[14],
            h[15]);
    for (int j = 0; j < ntpl; j++) {
        /* one line group per mesh point: t then the ndim values, 7 per line */
        int n = ndim + 1, k = 0;
        for (int i = 0; i < n; i += 7) {
            fputs("    ", f);
            for (; k < n && k < i + 7; k++) {
                double x = k == 0 ? ((o->ae || !p->t) ? 0.0 : p->t[j]) : p->u[(size_t)j * ndim + k - 1];
                put_es19(f, x);
            }
            fputc('\n', f);
        }
    }
    if (direction) {
        for (int i = 0; i < nfpr; i += 20) {
            for (int k = i; k < nfpr && k < i + 20; k++) fprintf(f, "%5d", p->icp[k]);
            fputc('\n', f);
        }
        real_lines(f, p->rldot, nfpr);
        for (int j = 0; j < ntpl; j++) real_lines(f, p->udot + (size_t)j * ndim, ndim);
    }
    /* PAR padded with zeros (or cut) to the effective NPAR */
    for (int i = 0; i < npar; i += 7) {
        fputs("    ", f);
        for (int k = i; k < npar && k < i + 7; k++) put_es19(f, k < p->npar && p->par ? p->par[k] : 0.0);
        fputc('\n', f);
    }
}

/* ---- d. blocks (io.DWriter.write_point) ---------------------------------- */

static const char *ty_letters(const abk_output *o, int itp)
{
    if (itp == 0 || itp % 10 == 4) return "";   /* RG and plain points: blank */
    int code = (itp >= -99 && itp <= 99) ? itp : itp % 10;
    return o->ty_names[code + 99];
}

static void write_d_block(struct abk_out *out, const abk_point *p, const double *v)
{
    const abk_output *o = &out->o;
    FILE *f = out->d;
    int br = abs(p->ibr), pt = point_number(p->ntot);
    char pre[40];
    snprintf(pre, sizeof pre, "%4d%6d         ", br, pt);
    if (out->dblocks) fputc('\n', f);
    static const char *const ae_lab[3] = {"Fold Function:", "BP   Function:", "Hopf Function:"};
    static const char *const bvp_lab[4] = {"Fold Function ", "BP   Function ", "PD   Function ",
                                           "TR   Function "};
    if (o->ae) {
        const double fn[3] = {p->fn_lp, p->fn_bp, p->fn_hb};
        for (int i = 0; i < 3; i++)
            if (!isnan(fn[i])) {
                fprintf(f, "%s%s", pre, ae_lab[i]);
                put_es(f, fn[i], 14, 5, 0);
                fputc('\n', f);
            }
        /* codimension-2 test functions of loci, l1 at Hopf points (io._codim2_lines) */
        static const char *const loc_lab[2][4] = {
            {"BT   Function:", "Cusp Function:", "ZH   Function:", NULL},
            {"BT   Function:", "GH   Function:", "ZH   Function:", "HH   Function:"}};
        if (p->locus == 2 || p->locus == 3) {
            const double lf[2][4] = {{p->fn_bt, p->fn_cp, p->fn_zh, NAN}, {p->fn_bt, p->l1, p->fn_zh, p->fn_hh}};
            int r = p->locus - 2;
            for (int i = 0; i < 4; i++)
                if (loc_lab[r][i] && !isnan(lf[r][i])) {
                    fprintf(f, "%s%s", pre, loc_lab[r][i]);
                    put_es(f, lf[r][i], 14, 5, 0);
                    if (r == 1 && i == 1) fputs(lf[r][i] < 0 ? " (supercritical)" : " (subcritical)", f);
                    fputc('\n', f);
                }
        } else if (!isnan(p->l1)) {
            fprintf(f, "%sLyapunov l1  :", pre);
            put_es(f, p->l1, 14, 5, 0);
            fputs(p->l1 < 0 ? " (supercritical)\n" : " (subcritical)\n", f);
        }
    } else {
        const double fn[4] = {p->fn_lp, p->fn_bp, p->fn_pd, p->fn_tr};
        for (int i = 0; i < 4; i++)
            if (!isnan(fn[i])) {
                fprintf(f, "%s%s", pre, bvp_lab[i]);
                put_es(f, fn[i], 14, 5, 0);
                fputc('\n', f);
            }
    }
    int nev = (p->nev > 0 && p->ev_re && p->ev_im) ? p->nev : 0;
    if (nev && o->ae) {
        fprintf(f, "\n%sEigenvalues  :   Stable:%4d\n", pre, p->nins);
        for (int k = 0; k < nev; k++) {
            fprintf(f, "%sEigenvalue%3d:", pre, k + 1);
            put_es(f, p->ev_re[k], 14, 5, 0);
            put_es(f, p->ev_im[k], 14, 5, 0);
            fputc('\n', f);
        }
    } else if (nev) {
        const double *logs = p->ev_logabs;
        fprintf(f, "%sMultipliers:     Stable:%4d\n", pre, p->nins);
        for (int k = 0; k < nev; k++) {
            double re = p->ev_re[k], im = p->ev_im[k];
            double m = logs ? exp(logs[k]) : hypot(re, im);
            if (isfinite(m) && isfinite(re) && isfinite(im)) {
                fprintf(f, "%sMultiplier%3d ", pre, k + 1);
                put_es(f, re, 14, 5, 0);
                put_es(f, im, 14, 5, 0);
                fputs("  Abs. Val.", f);
                put_es(f, m, 14, 5, 0);
            } else {   /* beyond double range: the Floquet exponent's size is what is known */
                fprintf(f, "%sMultiplier%3d  overflows:  log|mu| =", pre, k + 1);
                put_es(f, logs ? logs[k] : INFINITY, 14, 5, 0);
                fputs("  arg =", f);
                put_es(f, logs ? atan2(im, re) : 0.0, 12, 4, 0);
            }
            fputc('\n', f);
        }
    }
    fputc('\n', f);
    fputs(o->d_title, f);
    fprintf(f, "%4d%6d %3s%5d", printed_br(o, p), printed_pt(o, p), ty_letters(o, p->itp), p->lab);
    for (int i = 0; i < o->ncols; i++) put_es(f, v[i], 14, 5, 0);
    fputc('\n', f);
    if (p->niter > 0) {
        int it_pt = (o->ae && p->ntot > 1) ? point_number(p->ntot - 1) : pt;
        char ipre[40];
        snprintf(ipre, sizeof ipre, "%4d%6d         ", br, it_pt);
        fprintf(f, "\n%sIterations   :%4d\n", ipre, p->niter);
        if (!isnan(p->ds_next)) {
            fprintf(f, "%sNext Step    :", ipre);
            put_es(f, p->ds_next, 14, 5, 0);
            fputc('\n', f);
        }
    }
    fputs("===============================================\n", f);
    out->dblocks++;
}

/* ---- per point and notes ------------------------------------------------- */

static int check_files(abk_work *w, struct abk_out *out, int flush)
{
    FILE *fs[3] = {out->b, out->s, out->d};
    const char *names[3] = {out->b_path, out->s_path, out->d_path};
    for (int i = 0; i < 3; i++) {
        if (!fs[i]) continue;
        if ((flush && fflush(fs[i]) != 0) || ferror(fs[i])) {
            out->write_failed = 1;
            return abk_fail(w, ABK_ERR_IO, "writing '%s' failed: %s", names[i], strerror(errno));
        }
    }
    return ABK_OK;
}

int abk_output_point(abk_work *w, const abk_point *p)
{
    struct abk_out *out = w->out;
    if (!out || out->write_failed) return out ? ABK_ERR_IO : ABK_OK;
    int wrc = check_widths(w, &out->o, p);
    if (wrc != ABK_OK) return wrc;
    double v[ABK_MAXCOLS];
    column_values(&out->o, p, v);
    if (out->b) write_b_row(out, p, v);
    if (out->d) write_d_block(out, p, v);
    if (p->lab > 0 && out->s) write_s_record(out, p);
    return check_files(w, out, p->lab > 0);
}

void abk_output_note(abk_work *w, int ibr, int ntot, const char *text)
{
    struct abk_out *out = w ? w->out : NULL;
    if (!out || !out->d || out->write_failed) return;
    fprintf(out->d, "%4d%6d NOTE:%s\n", abs(ibr), point_number(ntot), text);
}

int abk_output_flush(abk_work *w)
{
    struct abk_out *out = w ? w->out : NULL;
    if (!out) return ABK_OK;
    if (out->write_failed) return ABK_ERR_IO;
    return check_files(w, out, 1);
}
