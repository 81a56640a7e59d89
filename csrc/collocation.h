/*
 * collocation.h -- orthogonal collocation on a mesh for u' = T f(u, p), t in [0, 1].
 *
 * On each mesh interval [tau_j, tau_j+1] (length h_j) the solution is a
 * polynomial of degree NCOL = m, represented by its values at the m+1
 * equally spaced points tau_j + k h_j / m, k = 0..m (AUTO's representation:
 * these are the t values of the s. records).  Neighbouring intervals share
 * their end values, so a solution on NTST intervals has NTST*m + 1 points
 * (row-major [point][component]).  The collocation equations are imposed at
 * the m Gauss-Legendre points of every interval.
 */
#ifndef ABK_COLLOCATION_H
#define ABK_COLLOCATION_H

#define ABK_NCOL_MIN 2
#define ABK_NCOL_MAX 7

typedef struct {
    int ncol;
    double z[ABK_NCOL_MAX];                      /* Gauss points in (0, 1) */
    double gw[ABK_NCOL_MAX];                     /* Gauss weights on [0, 1] */
    double lv[ABK_NCOL_MAX][ABK_NCOL_MAX + 1];   /* L_k(z_i) */
    double ld[ABK_NCOL_MAX][ABK_NCOL_MAX + 1];   /* dL_k/ds (z_i) */
    double wq[ABK_NCOL_MAX + 1];                 /* integral of L_k over [0, 1] */
    double dm[ABK_NCOL_MAX + 1];                 /* d^m L_k / ds^m (a constant) */
} abk_colloc;

/* Fills the tables for ncol in [2, 7]; returns 0, or -1 for a bad ncol. */
int abk_colloc_init(abk_colloc *c, int ncol);

/* Values (l) and s-derivatives (dl, may be NULL) of the m+1 Lagrange basis
 * polynomials on the nodes k/m at s (any real s). */
void abk_lagrange(int ncol, double s, double *l, double *dl);

/* Gauss-Legendre nodes and weights on [0, 1] for npts in [1, 10]. */
int abk_gauss_legendre(int npts, double *x, double *w);

/* The collocation-mesh t values (ntst*ncol + 1) of the mesh tm[0..ntst]. */
void abk_colloc_tpoints(const abk_colloc *c, int ntst, const double *tm, double *t);

/* Quadrature weights per collocation-mesh point: sum_q wq[q] g(t_q)
 * integrates the piecewise interpolant of g over [0, 1]. */
void abk_colloc_qweights(const abk_colloc *c, int ntst, const double *tm, double *wq);

/* The right-hand side g(u) = T f(u, p) of one problem with its derivatives:
 * dgdu n x n and dgdp n x np, column-major; both NULL asks for g only.
 * Returns 0 or a (negative) abk status. */
typedef int (*abk_rhs_fn)(void *ctx, const double *u, double *g, double *dgdu, double *dgdp);

/* Residual and Jacobian of the m*n collocation equations of one interval,
 *   r_(i,c) = sum_k ld[i][k] u_k[c] - h g_c(sum_k lv[i][k] u_k),
 * uj = the m+1 points of the interval (row-major, n per point).  jac, when
 * not NULL, is (m n) x (n (m+1) + np) column-major with leading dimension
 * m n; column k n + c is d/du_k[c], column n (m+1) + l is d/dp_l.
 * trace (may be NULL; needs jac): receives the Gauss quadrature of
 * trace(dg/du) over the interval in s, i.e. (1/h) int trace(T f_u) dt.
 * scratch: n (3 + n + np) doubles. */
int abk_colloc_interval(const abk_colloc *c, int n, int np, double h, const double *uj,
                        abk_rhs_fn fn, void *ctx, double *res, double *jac, double *trace,
                        double *scratch);

#endif
