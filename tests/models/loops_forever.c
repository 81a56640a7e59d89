#include <stdio.h>
#include <stdlib.h>
#include "auto_f2c.h"
/* u' = PAR(1) - u, except that PAR(2) > 1.75 makes func loop forever (a variant that
 * never ends); before looping it creates the file named by $LOOP_MARK, so a test
 * knows the loop has begun. */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)dfdp;
    if (par[1] > 1.75) {
        const char *mark = getenv("LOOP_MARK");
        if (mark) { FILE *fh = fopen(mark, "w"); if (fh) fclose(fh); }
        volatile unsigned long n = 0;
        for (;;) n++;
    }
    f[0] = par[0] - u[0];
    if (ijac >= 1) dfdu[0] = -1.0;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    u[0] = 0.0; par[0] = 0.0; par[1] = 1.0;
    return 0;
}
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
