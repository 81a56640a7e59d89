/*
 * mesh.h -- meshes of collocation solutions: evaluation and interpolation of
 * a piecewise polynomial solution, and mesh adaption by equidistribution.
 *
 * A solution is (ntst, ncol, tm[0..ntst], u[ntst*ncol+1][n]) as in
 * collocation.h.  Adaption equidistributes the local error estimate
 *   h_j^(m+1) |u^(m+1)| ,   u^(m+1) from the jumps of the (piecewise
 *   constant) m-th derivative between neighbouring intervals,
 * i.e. the new mesh puts equal integrals of |u^(m+1)|^(1/(m+1)) in every
 * interval.
 */
#ifndef ABK_MESH_H
#define ABK_MESH_H

/* tm[k] = k / ntst */
void abk_mesh_uniform(int ntst, double *tm);

/* The collocation-mesh t values of (ntst, ncol, tm): ntst*ncol + 1 values. */
void abk_mesh_tpoints(int ntst, int ncol, const double *tm, double *t);

/* Evaluate the piecewise polynomial at npts points t (any order, clamped
 * to [0, 1]); out: [npts][n]. */
void abk_mesh_eval(int n, int ntst, int ncol, const double *tm, const double *u,
                   int npts, const double *t, double *out);

/* Interpolate u (ntst, ncol, tm) onto (ntst2, ncol2, tm2): out has
 * (ntst2*ncol2 + 1) x n values.  tbuf: ntst2*ncol2 + 1 doubles. */
void abk_mesh_interp(int n, int ntst, int ncol, const double *tm, const double *u,
                     int ntst2, int ncol2, const double *tm2, double *out, double *tbuf);

/* A new mesh tm2[0..ntst2] equidistributing the error estimate of u.
 * periodic: the solution is periodic (derivative jumps wrap around at t=0).
 * scratch: ntst*(n+3) + 2 doubles.  Returns 0, or 1 when the estimate
 * vanishes everywhere (tm2 is then the old mesh mapped to ntst2 intervals). */
int abk_mesh_adapt(int n, int ntst, int ncol, const double *tm, const double *u, int periodic,
                   int ntst2, double *tm2, double *scratch);

#endif
