#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>
#include "auto_f2c.h"
/* u' = PAR(2) (PAR(1) - u): the branch is u = PAR(1) for any rate PAR(2) != 0.
 * PAR(2) > 5 makes the model break (NaN), a variant that must fail cleanly.
 * PAR(3) > 0 makes every call sleep PAR(3) ms, so a study's tasks last long
 * enough to kill a worker under them.  $ABHV_TEST_KILL_WORKER names a file: the first
 * call anywhere creates it (O_EXCL: exactly one process wins) and SIGKILLs the process
 * that runs the study's task (the parent of this isolated run) and itself, so that a test
 * kills a worker in the middle of a task without racing a thread against the study. */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    (void)ndim; (void)icp; (void)dfdp;
    const char *kill_mark = getenv("ABHV_TEST_KILL_WORKER");
    if (kill_mark) {
        int fd = open(kill_mark, O_CREAT | O_EXCL | O_WRONLY, 0644);
        if (fd >= 0) {
            close(fd);
            kill(getppid(), SIGKILL);
            raise(SIGKILL);
        }
    }
    if (par[2] > 0) {
        struct timespec ts = {0, (long)(par[2] * 1e6)};
        nanosleep(&ts, NULL);
    }
    f[0] = par[1] > 5 ? NAN : par[1] * (par[0] - u[0]);
    if (ijac >= 1) dfdu[0] = -par[1];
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
