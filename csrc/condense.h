/*
 * condense.h -- the linear systems of collocation boundary-value problems,
 * solved in O(NTST) time and memory (no dense global matrix anywhere).
 *
 * Unknowns: x = (u on the collocation mesh, ntpl = N m + 1 points of n
 * components, row-major; then np parameters).  Equations:
 *   - N interval blocks of m n collocation rows, each touching the m+1
 *     points of its interval and the parameters   (blk, rc)
 *   - n boundary rows  bca u(0) + bcb u(1) + bcp p  (bca/bcb/bcp, rbc)
 *   - np border rows touching everything (integral / arclength conditions)
 *                                                    (brd, rb)
 * Factorisation:
 *   1. condensation of parameters: in each interval the n(m-1) interior
 *      unknowns are eliminated (LU with row pivoting of the m n x n(m-1)
 *      interior column block), leaving n rows  A_j u_j + B_j u_j+1 + C_j p;
 *      the border rows are cleared of interior unknowns the same way;
 *   2. block elimination of the mesh points u_1 .. u_N-1, each a 2n x n
 *      pivoted LU of the running block stacked on the next interval;
 *   3. a dense (2n + np) system in u_0, u_N, p.
 * The factorisation is kept so that further right-hand sides (chord
 * iterations, tangents) cost one O(N) sweep.
 *
 * The condensed blocks A_j, B_j stay available: -B_j^-1 A_j is the
 * collocation transfer matrix of interval j (its product is the monodromy
 * matrix, used by floquet.c), and det(full) / prod_j det(G_j), G_j the
 * interval's Jacobian with respect to (interior, u_j+1), is the determinant
 * of the bordered shooting system: free of the spurious sign changes that
 * the local collocation factors introduce.
 */
#ifndef ABK_CONDENSE_H
#define ABK_CONDENSE_H

#include <stddef.h>

typedef struct {
    int n, m, N, np;   /* state dim, NCOL, NTST, parameters (= border rows) */
    int K;             /* n (m-1): interior unknowns per interval */
    int nr;            /* m n rows per interval */
    int nc;            /* n (m+1) + np columns of an interval block */
    int ne;            /* 2n + np "outer" columns: u_j, u_j+1, p */
    int ntpl;          /* N m + 1 */
    int nx;            /* ntpl n + np unknowns */
    int nf;            /* 2n + np: size of the final dense system */

    /* ---- inputs, filled before abk_bsys_factor (brd is overwritten by it) ---- */
    double *blk;       /* N blocks nr x nc, column-major, ld nr */
    double *bca, *bcb; /* n x n, ld n */
    double *bcp;       /* n x np, ld n */
    double *brd;       /* np rows of nx entries: brd[b*nx + q*n + c], params at ntpl*n */

    /* ---- factorisation ---- */
    double *lui;       /* N * nr*K: LU of the interior block */
    int *ipi;          /* N * K */
    double *ext;       /* N * nr*ne: transformed outer columns; rows K.. = [A_j B_j C_j] */
    double *ybi;       /* N * np*K: border multipliers of the interiors */
    double *lur;       /* (N-1) * 2n*n: LU of the reduction pivot blocks */
    int *ipr;          /* (N-1) * n */
    double *prw;       /* (N-1) * n*ne: pivot rows, columns [u_0 | u_k+1 | p] */
    double *ybr;       /* (N-1) * np*n */
    double *fin;       /* nf x nf LU */
    int *ipf;          /* nf */
    double *run;       /* n x ne running block [u_0 | u_k | p] */
    double *stk;       /* 2n x (3n + np) stacked reduction block */

    /* ---- B_j factors (for Floquet and the scaled determinant) ---- */
    int have_b;
    double *blu;       /* N * n*n: LU of B_j */
    int *ipb;          /* N * n */

    /* ---- determinants of the last factorisation (computed with want_b only;
     *      det_sign = 0, det_log = NAN otherwise) ---- */
    int det_sign;      /* sign of det(full), up to a fixed permutation sign */
    double det_log;    /* log|det(full)| */
    int sdet_sign;     /* sign of det(full)/prod det(G_j) (needs want_b) */
    double sdet_log;
    int singular;      /* 1: an exactly zero pivot was met */
    int fin_info;      /* the final dense LU's info */

    /* ---- solve scratch ---- */
    double *rcw;       /* N * nr */
    double *rho;       /* N * n */
    double *rbw;       /* np */
    double *fz;        /* nf */
} abk_bsys;

/* Allocates a system; returns NULL when out of memory or sizes are bad. */
abk_bsys *abk_bsys_new(int n, int m, int N, int np);
void abk_bsys_free(abk_bsys *S);

/* Factor the system currently held in blk/bca/bcb/bcp/brd (brd is used as
 * workspace and must be refilled before the next factorisation).  want_b:
 * also factor the B_j blocks (transfer matrices) and compute the determinants
 * (det_*, sdet_*); without it they are not computed.
 * Returns 0, or 1 if the system is singular (an exactly zero pivot). */
int abk_bsys_factor(abk_bsys *S, int want_b);
/* What want_b adds, afterwards, from the factors the last abk_bsys_factor kept.
 * Returns 0, or 1 if that factorisation was singular. */
int abk_bsys_dets(abk_bsys *S);

/* Solve with the last factorisation.  rc: N*nr collocation right-hand sides
 * (interval-major), rbc: n, rb: np.  x: nx.  The inputs are not changed.
 * Returns 0, or -1 if the last factorisation was singular. */
int abk_bsys_solve(abk_bsys *S, const double *rc, const double *rbc, const double *rb, double *x);

/* The condensed blocks of interval j (n x n, leading dimension *ld). */
const double *abk_bsys_A(const abk_bsys *S, int j, int *ld);
const double *abk_bsys_B(const abk_bsys *S, int j, int *ld);

/* ---- small dense kernels --------------------------------------------
 * The blocks here are tiny (at most NCOL*NDIM rows), where a threaded BLAS
 * spends more time waking threads than computing; these plain loops keep
 * LAPACK's storage conventions (column-major, 1-based pivots). */
/* LU with partial pivoting of an m x n matrix (m >= n).  Returns 0, or k+1
 * if the k-th pivot is exactly zero (the factorisation stops there). */
int abk_dk_lu(int m, int n, double *a, int lda, int *ipiv);
/* The same elimination on a square matrix, continuing past an exactly zero pivot
 * as LAPACK's dgetf2 does (returns the first such k + 1, 0 if none); the factors
 * are dgetrs's (unit lower L, U, 1-based row interchanges). */
int abk_dk_lu_full(int n, double *a, int lda, int *ipiv);
/* Solve A X = B (n x nrhs, leading dimension ldb) with the factors of abk_dk_lu. */
void abk_dk_lu_solve(int n, const double *lu, int lda, const int *ipiv, double *b, int ldb,
                     int nrhs);
/* QR of the n x n matrix a (destroyed): q (n x n, orthogonal) and r (n x n,
 * upper triangular), both leading dimension n.  work: n doubles. */
void abk_dk_qr(int n, double *a, double *q, double *r, double *work);

/* ---- LAPACK: eigenvalues of small matrices ---------------------------- */
void dgeev_(const char *jobvl, const char *jobvr, const int *n, double *a, const int *lda,
            double *wr, double *wi, double *vl, const int *ldvl, double *vr, const int *ldvr,
            double *work, const int *lwork, int *info, size_t, size_t);

#endif
