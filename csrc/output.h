/*
 * output.h -- the kernel's optional b./s./d. writer (output.c).
 *
 * The caller (Python's cwriter.py) fills an abk_output with everything that
 * decides WHAT is written -- the header text, the b. columns, the stability
 * and IIS flags -- from the same rules as its own writers; this file only
 * formats numbers as Fortran's ES19.10E3 / ES14.5 and streams the lines, so
 * the files are byte-identical to the Python writers' (io.py).
 */
#ifndef ABK_OUTPUT_H
#define ABK_OUTPUT_H

#include "internal.h"

/* Copy cb.output and open its files (w->out stays NULL when there is no
 * output).  ABK_OK, ABK_ERR_IO (cannot open: path and cause in
 * info.message), ABK_ERR_NOMEM or ABK_ERR_SETTINGS (bad column list). */
int abk_output_open(abk_work *w);
/* Write one accepted point (b. row, d. block, s. record when labelled);
 * flushes all files at labelled points.  ABK_OK or ABK_ERR_IO. */
int abk_output_point(abk_work *w, const abk_point *p);
/* A kernel note as the d. line '   4   138 NOTE:text'. */
void abk_output_note(abk_work *w, int ibr, int ntot, const char *text);
/* Flush every file (after the run: what stdio still holds must reach the disk
 * before the run may end in ABK_OK).  ABK_OK (also without output) or ABK_ERR_IO. */
int abk_output_flush(abk_work *w);
/* Close the files and free the state; safe to call twice. */
void abk_output_close(abk_work *w);

#endif
