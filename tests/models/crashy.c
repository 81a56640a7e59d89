#include "auto_f2c.h"
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
/* u' = p - u, with a deliberate failure once PAR(1) passes 0.05 (a few points
 * into the run) or in stpnt: $ABHV_TEST_CRASH names where and how, e.g.
 * "func:segv", "stpnt:abort", "func:fpe", "func:exit0", "func:exit3",
 * "func:loop", "func:stack", "pvls:segv".  Unset: a well-behaved model. */
static volatile int zero = 0, one = 1;
static volatile double *null_ptr = NULL;

static int depth(int n) { volatile char pad[4096]; pad[0] = (char)n; return depth(n + 1) + pad[0]; }

static void fail(const char *where)
{
    const char *how = getenv("ABHV_TEST_CRASH");
    size_t n = strlen(where);
    if (!how || strncmp(how, where, n) != 0 || how[n] != ':') return;
    how += n + 1;
    if (!strcmp(how, "segv")) *null_ptr = 1.0;
    else if (!strcmp(how, "abort")) abort();
    else if (!strcmp(how, "fpe")) zero = one / zero;   /* two unknowns: a real idiv */
    else if (!strcmp(how, "exit0")) exit(0);
    else if (!strcmp(how, "exit3")) exit(3);
    else if (!strcmp(how, "loop")) {
        /* $ABHV_TEST_LOOP_MARK: a file created on entering the loop, so that a test
         * signals a run it knows is stuck here instead of guessing by the clock */
        const char *mark = getenv("ABHV_TEST_LOOP_MARK");
        FILE *f = mark ? fopen(mark, "w") : NULL;
        if (f) fclose(f);
        for (;;) zero = zero;
    }
    else if (!strcmp(how, "stack")) zero = depth(0);
}

int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
    if (par[0] > 0.05) fail("func");
    f[0] = par[0] - u[0];
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{
    (void)ndim; (void)t;
    fail("stpnt");
    u[0] = 0;
    par[0] = 0;
    return 0;
}
int pvls(integer ndim, const doublereal *u, doublereal *par)
{
    (void)ndim; (void)u;
    if (par[0] > 0.05) fail("pvls");
    return 0;
}
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
