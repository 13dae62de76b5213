"""Hand-written C of the export: the state struct, init/step/trial-boundary glue, example, Makefile.

Bookkeeping only: copies between the state and the generated Functions' arguments, the trial
memory indexed by the trial clock, argument checks. Every number of the control law comes from
the generated code (`mlrt_generated.c`). Filled with `string.Template` ($NAME placeholders).
"""

from __future__ import annotations

HEADER = r"""/* mlrt_controller.h: the LPIDDC controller of the magnetically levitated rotary table, exported
 * by mlrt-design $VERSION from configuration $DIGEST (precision: $PRECISION).
 *
 * Generated code: mlrt_generated.c/.h (CasADi CodeGenerator, from the Functions the toolkit's
 * simulation runs). This header and mlrt_controller.c hold the state and the bookkeeping only.
 *
 * Per sample (every $SAMPLE_TIME_MS ms), mlrt_step():
 *   in:  raw[axis * MLRT_N_RAW + j]  the sensor's raw samples of the sample period, at the
 *                                   oversampling rate ($N_RAW per axis and sample, oldest first,
 *                                   the newest taken at the sample instant) [m for x, y, z; rad
 *                                   for alpha, beta, gamma]; the controller keeps the newest
 *                                   MLRT_MEDIAN_WINDOW in its median filter;
 *        ref[axis]                  the reference pose at the sample [m, rad] (an input: any
 *                                   trajectory; the ILC learns over trials of MLRT_N_TRIAL samples);
 *        k                          the trial clock: the sample's index in the trial, 0..MLRT_N_TRIAL-1.
 *   out: mlrt_output (below): the eight phase currents [A], the applied wrench s*u [N, N m],
 *        the scale s of the current limit [-], and diagnostics.
 *   Runs: median filter, e = (r + u_ILC[k]) - y, the discretised PID and the disturbance
 *   observer (switched by the controller M1..M4), $DELAY sample(s) of computation delay, the
 *   allocation I = Gamma(y)^+ (u + hold) with the limit +-$LIMIT A by direction-preserving scaling
 *   ($GAMMA), and stores e_ILC[k] = r - y for the learning law.
 * After the last sample of a trial, mlrt_trial_boundary(): the learning law's update
 *   (ilc.law = "$LAW": $LAW_TEXT) for every axis; nothing for M1, M2.
$LAW_NOTE *
 * Axes, in order: $AXES.
 * Memory: everything$MEMORY_EXCEPT lives in mlrt_state (MLRT_STATE_BYTES = $STATE_BYTES bytes on an LP64 target
 * with this precision; mlrt_state_size() returns sizeof); no allocation, no mutable globals, so
 * any number of instances run independently (re-entrant). Not thread-safe per instance.
 * Return codes: 0 ok, -1 bad argument, -2 a generated function failed$RETURN_CODES.
 */
#ifndef MLRT_CONTROLLER_H
#define MLRT_CONTROLLER_H

#include <stddef.h>
#include "mlrt_generated.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MLRT_N_AXES $N_AXES
#define MLRT_N_PHASES $N_PHASES
#define MLRT_N_RAW $N_RAW
#define MLRT_MEDIAN_WINDOW $N_WINDOW
#define MLRT_N_TRIAL $N_TRIAL
#define MLRT_N_PID $N_PID
#define MLRT_N_OBSERVER $N_OBSERVER
#define MLRT_N_DELAY $N_DELAY
/* the controller's dynamic state, mlrt_get_state/mlrt_set_state order: window, PID, observer, delay */
#define MLRT_N_STATE $N_STATE
#define MLRT_SAMPLE_TIME $SAMPLE_TIME
#define MLRT_STATE_BYTES $STATE_BYTES
#define MLRT_SZ_ARG $SZ_ARG
#define MLRT_SZ_RES $SZ_RES
#define MLRT_SZ_IW $SZ_IW
#define MLRT_SZ_W $SZ_W
$LEARNING_DEFINES
typedef struct mlrt_output {
    casadi_real currents[MLRT_N_PHASES]; /* phase currents [A] */
    casadi_real wrench[MLRT_N_AXES];     /* applied command s*u [N (x, y, z), N m (alpha, beta, gamma)] */
    casadi_real scale;                   /* s in [0, 1] of the current limit [-] */
    casadi_real measured[MLRT_N_AXES];   /* median-filtered position y [m, rad] */
    casadi_real u_net[MLRT_N_AXES];      /* u_PID - u_d before the delay [N, N m] */
    casadi_real u_d[MLRT_N_AXES];        /* observer's disturbance compensation [N, N m] */
} mlrt_output;

typedef struct mlrt_state {
    casadi_real window[MLRT_N_AXES * MLRT_MEDIAN_WINDOW]; /* raw samples, oldest first [m, rad] */
    casadi_real pid[$N_PID_ALLOC];
    casadi_real observer[$N_OBSERVER_ALLOC];
    casadi_real delay[$N_DELAY_ALLOC];
    casadi_real u_ilc[MLRT_N_AXES * MLRT_N_TRIAL]; /* ILC feed-forward of this trial [m, rad] */
    casadi_real e_ilc[MLRT_N_AXES * MLRT_N_TRIAL]; /* stored error r - y of this trial [m, rad] */
    casadi_real next_window[MLRT_N_AXES * MLRT_MEDIAN_WINDOW];
    casadi_real next_pid[$N_PID_ALLOC];
    casadi_real next_observer[$N_OBSERVER_ALLOC];
    casadi_real next_delay[$N_DELAY_ALLOC];
    casadi_real ilc_k[MLRT_N_AXES];
    casadi_real error_k[MLRT_N_AXES];
    casadi_real u_next[MLRT_N_TRIAL];
    casadi_real w[MLRT_SZ_W];
    casadi_real dc_on;
    const casadi_real *arg[MLRT_SZ_ARG];
    casadi_real *res[MLRT_SZ_RES];
    casadi_int iw[$SZ_IW_ALLOC];
$LEARNING_FIELDS    long trial;      /* completed trials */
    int controller;  /* 1..4: M1 PID, M2 PIDDC, M3 LPID, M4 LPIDDC */
    int learning;    /* the ILC runs (M3, M4) */
} mlrt_state;

/* sizeof(mlrt_state) [bytes] */
size_t mlrt_state_size(void);
/* Rest at the measured pose y0 [m, rad] carrying u_rest [N, N m] (zeros: the weight held by the
 * allocation); the ILC memory cleared. controller: 1..4 (M1..M4). */
int mlrt_init(mlrt_state *s, int controller, const casadi_real y0[MLRT_N_AXES],
              const casadi_real u_rest[MLRT_N_AXES]);
/* One sample (see above). */
int mlrt_step(mlrt_state *s, long k, const casadi_real raw[MLRT_N_AXES * MLRT_N_RAW],
              const casadi_real ref[MLRT_N_AXES], mlrt_output *out);
/* The learning law's update after the last sample of a trial (no-op for M1, M2). */
int mlrt_trial_boundary(mlrt_state *s);
/* Copy the dynamic state (MLRT_N_STATE values) out of / into an instance. */
int mlrt_get_state(const mlrt_state *s, casadi_real x[MLRT_N_STATE]);
int mlrt_set_state(mlrt_state *s, const casadi_real x[MLRT_N_STATE]);
/* The ILC feed-forward of one axis for the coming trial (MLRT_N_TRIAL values)$GET_ILC_NOTE. */
int mlrt_get_ilc(const mlrt_state *s, int axis, casadi_real u[MLRT_N_TRIAL]);
/* Complete the learning law's update of the coming trial now$FINISH_NOTE. */
int mlrt_ilc_finish(mlrt_state *s);
$LEARNING_DECLS
#ifdef __cplusplus
}
#endif
#endif
"""

SOURCE = r"""/* mlrt_controller.c: bookkeeping around the generated controller (see mlrt_controller.h). */
#include "mlrt_controller.h"

static void copy_real(const casadi_real *from, casadi_real *to, long n) {
    long i;
    for (i = 0; i < n; ++i) to[i] = from[i];
}
$ROWS
size_t mlrt_state_size(void) { return sizeof(mlrt_state); }

int mlrt_init(mlrt_state *s, int controller, const casadi_real y0[MLRT_N_AXES],
              const casadi_real u_rest[MLRT_N_AXES]) {
    long i;
    unsigned char *bytes = (unsigned char *)s;
    if (!s || !y0 || !u_rest || controller < 1 || controller > 4) return -1;
    for (i = 0; i < (long)sizeof(mlrt_state); ++i) bytes[i] = 0; /* the ILC memory included */
    s->controller = controller;
    s->dc_on = (controller == 2 || controller == 4) ? 1 : 0;
    s->learning = (controller == 3 || controller == 4);
    s->trial = 0;
$INIT_LEARNING    s->arg[0] = y0;
    s->arg[1] = u_rest;
    s->arg[2] = &s->dc_on;
    s->res[0] = s->window;
    s->res[1] = s->pid;
    s->res[2] = s->observer;
    s->res[3] = s->delay;
    return mlrt_ctrl_rest(s->arg, s->res, s->iw, s->w, 0) ? -2 : 0;
}

int mlrt_step(mlrt_state *s, long k, const casadi_real raw[MLRT_N_AXES * MLRT_N_RAW],
              const casadi_real ref[MLRT_N_AXES], mlrt_output *out) {
    int a;
    if (!s || !raw || !ref || !out || k < 0 || k >= MLRT_N_TRIAL) return -1;
$STEP_LEARNING    for (a = 0; a < MLRT_N_AXES; ++a) s->ilc_k[a] = s->u_ilc[a * MLRT_N_TRIAL + k];
    s->arg[0] = s->window;
    s->arg[1] = s->pid;
    s->arg[2] = s->observer;
    s->arg[3] = s->delay;
    s->arg[4] = raw;
    s->arg[5] = ref;
    s->arg[6] = s->ilc_k;
    s->arg[7] = &s->dc_on;
    s->res[0] = out->currents;
    s->res[1] = out->wrench;
    s->res[2] = &out->scale;
    s->res[3] = out->measured;
    s->res[4] = s->error_k;
    s->res[5] = out->u_net;
    s->res[6] = out->u_d;
    s->res[7] = s->next_window;
    s->res[8] = s->next_pid;
    s->res[9] = s->next_observer;
    s->res[10] = s->next_delay;
    if (mlrt_ctrl_step(s->arg, s->res, s->iw, s->w, 0)) return -2;
    copy_real(s->next_window, s->window, MLRT_N_AXES * MLRT_MEDIAN_WINDOW);
    copy_real(s->next_pid, s->pid, MLRT_N_PID);
    copy_real(s->next_observer, s->observer, MLRT_N_OBSERVER);
    copy_real(s->next_delay, s->delay, MLRT_N_DELAY);
    for (a = 0; a < MLRT_N_AXES; ++a) s->e_ilc[a * MLRT_N_TRIAL + k] = s->error_k[a];
    return 0;
}

$BOUNDARY
int mlrt_get_state(const mlrt_state *s, casadi_real x[MLRT_N_STATE]) {
    if (!s || !x) return -1;
    copy_real(s->window, x, MLRT_N_AXES * MLRT_MEDIAN_WINDOW);
    x += MLRT_N_AXES * MLRT_MEDIAN_WINDOW;
    copy_real(s->pid, x, MLRT_N_PID);
    copy_real(s->observer, x + MLRT_N_PID, MLRT_N_OBSERVER);
    copy_real(s->delay, x + MLRT_N_PID + MLRT_N_OBSERVER, MLRT_N_DELAY);
    return 0;
}

int mlrt_set_state(mlrt_state *s, const casadi_real x[MLRT_N_STATE]) {
    if (!s || !x) return -1;
    copy_real(x, s->window, MLRT_N_AXES * MLRT_MEDIAN_WINDOW);
    x += MLRT_N_AXES * MLRT_MEDIAN_WINDOW;
    copy_real(x, s->pid, MLRT_N_PID);
    copy_real(x + MLRT_N_PID, s->observer, MLRT_N_OBSERVER);
    copy_real(x + MLRT_N_PID + MLRT_N_OBSERVER, s->delay, MLRT_N_DELAY);
    return 0;
}

int mlrt_get_ilc(const mlrt_state *s, int axis, casadi_real u[MLRT_N_TRIAL]) {
    if (!s || !u || axis < 0 || axis >= MLRT_N_AXES) return -1;
    copy_real(s->u_ilc + axis * MLRT_N_TRIAL, u, MLRT_N_TRIAL);
    return 0;
}
"""

MAIN = r"""/* main.c: run a CSV of sensor readings through the exported controller, write the currents.
 *
 *   ./mlrt_example CONTROLLER IN.csv OUT.csv$MAIN_USAGE
 *
 * CONTROLLER: 1..4 (M1 PID, M2 PIDDC, M3 LPID, M4 LPIDDC). IN.csv: one header line, then one
 * line per sample: k (the trial clock, 0..MLRT_N_TRIAL-1), MLRT_N_AXES*MLRT_N_RAW raw sensor
 * samples (axis after axis, oldest first) [m, rad], MLRT_N_AXES reference values [m, rad].
 * The controller starts at rest at the first line's newest raw samples; after every sample with
 * k == MLRT_N_TRIAL-1 the learning law updates. OUT.csv: k, the phase currents [A], the scale s.$MAIN_NOTE
 */
#include <stdio.h>
#include <stdlib.h>
#include "mlrt_controller.h"

#define N_COLUMNS (1 + MLRT_N_AXES * MLRT_N_RAW + MLRT_N_AXES)

static int read_line(FILE *in, double *values) {
    int i, c;
    for (i = 0; i < N_COLUMNS; ++i) {
        if (fscanf(in, " %lf", &values[i]) != 1) return 0;
        c = fgetc(in);
        if (c != ',' && c != '\n' && c != '\r' && c != EOF) return 0;
    }
    return 1;
}

int main(int argc, char **argv) {
    static mlrt_state state; /* large (ILC trial memory): not on the stack */
    mlrt_output out;
    double values[N_COLUMNS];
    casadi_real raw[MLRT_N_AXES * MLRT_N_RAW], ref[MLRT_N_AXES], y0[MLRT_N_AXES], u0[MLRT_N_AXES];
    FILE *in, *fout;
    int c, i, first = 1;
    long k, n = 0;
    if ($MAIN_ARGC) {
        fprintf(stderr, "usage: %s CONTROLLER(1..4) IN.csv OUT.csv$MAIN_USAGE\n", argv[0]);
        return 2;
    }
    in = fopen(argv[2], "r");
    if (!in) { perror(argv[2]); return 2; }
    while ((c = fgetc(in)) != '\n' && c != EOF) {}
    fout = fopen(argv[3], "w");
    if (!fout) { perror(argv[3]); fclose(in); return 2; }
    fprintf(fout, "k");
    for (i = 0; i < MLRT_N_PHASES; ++i) fprintf(fout, ",i%d", i + 1);
    fprintf(fout, ",scale\n");
    while (read_line(in, values)) {
        k = (long)values[0];
        for (i = 0; i < MLRT_N_AXES * MLRT_N_RAW; ++i) raw[i] = (casadi_real)values[1 + i];
        for (i = 0; i < MLRT_N_AXES; ++i) ref[i] = (casadi_real)values[1 + MLRT_N_AXES * MLRT_N_RAW + i];
        if (first) {
            for (i = 0; i < MLRT_N_AXES; ++i) {
                y0[i] = raw[i * MLRT_N_RAW + MLRT_N_RAW - 1];
                u0[i] = 0;
            }
            if (mlrt_init(&state, atoi(argv[1]), y0, u0)) {
                fprintf(stderr, "bad controller %s (1..4)\n", argv[1]);
                return 2;
            }
$MAIN_LEARNING            first = 0;
        }
        if (mlrt_step(&state, k, raw, ref, &out)) { fprintf(stderr, "step failed at line %ld\n", n + 2); return 1; }
        fprintf(fout, "%ld", k);
        for (i = 0; i < MLRT_N_PHASES; ++i) fprintf(fout, ",%.17g", (double)out.currents[i]);
        fprintf(fout, ",%.17g\n", (double)out.scale);
        if (k == MLRT_N_TRIAL - 1 && mlrt_trial_boundary(&state)) return 1;
        ++n;
    }
    fclose(in);
    fclose(fout);
    fprintf(stderr, "%ld samples\n", n);
    return 0;
}
"""

MAKEFILE = r"""# Build the exported controller: a shared library, a static library and the example.
# CFLAGS: strict C99 at -O2 with IEEE arithmetic, the build the equivalence with the simulation is
# tested on. A known target may try e.g. make CFLAGS="-std=c99 -O3 -march=native" (not portable;
# no measurable gain per sample on an x86-64 build machine, benchmarks/bench_export.py).
# -ffast-math is not recommended: the equivalence (1e-9 relative) is verified for IEEE builds only.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
SOURCES = mlrt_generated.c mlrt_controller.c

all: libmlrt_controller.so libmlrt_controller.a mlrt_example

libmlrt_controller.so: $$(SOURCES) mlrt_generated.h mlrt_controller.h
	$$(CC) $$(CFLAGS) -fPIC -shared $$(SOURCES) -o $$@ -lm

libmlrt_controller.a: $$(SOURCES) mlrt_generated.h mlrt_controller.h
	$$(CC) $$(CFLAGS) -c mlrt_generated.c -o mlrt_generated.o
	$$(CC) $$(CFLAGS) -c mlrt_controller.c -o mlrt_controller.o
	ar rcs $$@ mlrt_generated.o mlrt_controller.o

mlrt_example: main.c libmlrt_controller.a
	$$(CC) $$(CFLAGS) main.c libmlrt_controller.a -o $$@ -lm

clean:
	rm -f *.o *.a *.so mlrt_example

.PHONY: all clean
"""

#: put in front of the generated C: CasADi's generated functions keep parameters they do not
#: use (iw, w, mem of the standard signature), which -Wextra -Werror rejects
GENERATED_PROLOGUE = """/* added by mlrt-design: the generated functions keep unused parameters of CasADi's signature */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
"""

#: the learning law's parts of the header and the source (substituted as they are, no placeholders)
PD_BOUNDARY = r"""int mlrt_trial_boundary(mlrt_state *s) {
    int a;
    if (!s) return -1;
    if (s->learning) {
        for (a = 0; a < MLRT_N_AXES; ++a) {
            s->arg[0] = s->u_ilc + a * MLRT_N_TRIAL;
            s->arg[1] = s->e_ilc + a * MLRT_N_TRIAL;
            s->res[0] = s->u_next;
            if (mlrt_ilc_update(s->arg, s->res, s->iw, s->w, 0)) return -2;
            copy_real(s->u_next, s->u_ilc + a * MLRT_N_TRIAL, MLRT_N_TRIAL);
        }
    }
    s->trial += 1;
    return 0;
}

int mlrt_ilc_finish(mlrt_state *s) { return s ? 0 : -1; }
"""

NO_DEFINES = r"""/* norm-optimal ILC: the operators W = [M_u M_e] (N x 2N per axis) of one loop's design, row-major,
 * read from MLRT_LEARNING_FILE (see mlrt_load_learning) */
#define MLRT_LEARNING_FILE "mlrt_learning.bin"
#define MLRT_LEARNING_SHA256 "{sha256}"
#define MLRT_LEARNING_VALUES {values}L /* per loop: MLRT_N_AXES * MLRT_N_TRIAL * 2 * MLRT_N_TRIAL */
#define MLRT_LEARNING_BYTES (MLRT_LEARNING_VALUES * (long)sizeof(casadi_real)) /* {bytes} */
"""

NO_FIELDS = r"""    const casadi_real *ilc_data; /* W of this controller's loop (mlrt_set_learning), read only, shareable */
    casadi_real ilc_prev[MLRT_N_AXES * 2 * MLRT_N_TRIAL]; /* per axis [u_k; e_k], the trial learnt from */
    long rows_done;  /* rows of the coming trial's u_ILC computed so far */
"""

NO_DECLS = r"""/* Read the operators of controller 3 (M3's design) or 4 (M4's) from the file `path` (MLRT_LEARNING_FILE,
 * 2 * MLRT_LEARNING_BYTES bytes: M3's section, then M4's) into `data` (MLRT_LEARNING_VALUES values,
 * the caller's memory; stdio, at start-up). 0 ok, -1 bad argument, -4 the file is missing or not of
 * that size, -5 the host is not little-endian. Check MLRT_LEARNING_SHA256 (sha256sum) beforehand. */
int mlrt_load_learning(const char *path, int controller, casadi_real *data);
/* Point an instance (after mlrt_init) at the operators of its controller's loop; the data are only
 * read, so instances may share them. Required before the first trial boundary of M3, M4. */
int mlrt_set_learning(mlrt_state *s, const casadi_real *data);
"""

NO_INIT = r"""    s->rows_done = MLRT_N_TRIAL; /* the first trial: u_ILC = 0, nothing to compute */
"""

NO_STEP = r"""    if (s->learning && s->rows_done <= k) {
        int rc = ilc_rows(s, k + 1); /* row k of the update: 2 N multiply-adds per axis */
        if (rc) return rc;
    }
"""

NO_BOUNDARY = r"""int mlrt_trial_boundary(mlrt_state *s) {
    int a, rc;
    if (!s) return -1;
    if (s->learning) {
        if (!s->ilc_data) return -3;
        if (s->rows_done < MLRT_N_TRIAL && (rc = ilc_rows(s, MLRT_N_TRIAL)) != 0) return rc;
        for (a = 0; a < MLRT_N_AXES; ++a) {
            copy_real(s->u_ilc + a * MLRT_N_TRIAL, s->ilc_prev + 2L * a * MLRT_N_TRIAL, MLRT_N_TRIAL);
            copy_real(s->e_ilc + a * MLRT_N_TRIAL, s->ilc_prev + (2L * a + 1) * MLRT_N_TRIAL, MLRT_N_TRIAL);
        }
        s->rows_done = 0; /* the rows are computed by mlrt_step, row k at sample k (or mlrt_ilc_finish) */
    }
    s->trial += 1;
    return 0;
}

int mlrt_ilc_finish(mlrt_state *s) {
    if (!s) return -1;
    return (s->learning && s->rows_done < MLRT_N_TRIAL) ? ilc_rows(s, MLRT_N_TRIAL) : 0;
}

int mlrt_set_learning(mlrt_state *s, const casadi_real *data) {
    if (!s || !data) return -1;
    s->ilc_data = data;
    return 0;
}

int mlrt_load_learning(const char *path, int controller, casadi_real *data) {
    union { unsigned int i; unsigned char c[sizeof(unsigned int)]; } probe;
    FILE *f;
    size_t got;
    if (!path || !data || controller < 3 || controller > 4) return -1;
    probe.i = 1u;
    if (probe.c[0] != 1) return -5;
    f = fopen(path, "rb");
    if (!f) return -4;
    if (fseek(f, 0L, SEEK_END) != 0 || ftell(f) != 2L * MLRT_LEARNING_BYTES
        || fseek(f, (controller - 3) * MLRT_LEARNING_BYTES, SEEK_SET) != 0) {
        fclose(f);
        return -4;
    }
    got = fread(data, sizeof(casadi_real), (size_t)MLRT_LEARNING_VALUES, f);
    fclose(f);
    return got == (size_t)MLRT_LEARNING_VALUES ? 0 : -4;
}
"""

#: before mlrt_step in the source: the rows of the spread update
NO_ROWS = r"""#include <stdio.h>

/* rows [rows_done, upto) of every axis's u_(k+1) = W [u_k; e_k] (the generated mlrt_ilc_row per row) */
static int ilc_rows(mlrt_state *s, long upto) {
    long i;
    int a;
    if (!s->ilc_data) return -3;
    for (i = s->rows_done; i < upto; ++i) {
        for (a = 0; a < MLRT_N_AXES; ++a) {
            s->arg[0] = s->ilc_prev + 2L * a * MLRT_N_TRIAL;
            s->arg[1] = s->ilc_data + ((long)a * MLRT_N_TRIAL + i) * 2L * MLRT_N_TRIAL;
            s->res[0] = s->u_ilc + (long)a * MLRT_N_TRIAL + i;
            if (mlrt_ilc_row(s->arg, s->res, s->iw, s->w, 0)) return -2;
        }
    }
    s->rows_done = upto;
    return 0;
}
"""

NO_MAIN = r"""            if (state.learning) { /* norm-optimal: the operators of this controller's loop */
                static casadi_real learning[MLRT_LEARNING_VALUES];
                const char *path = argc > 4 ? argv[4] : MLRT_LEARNING_FILE;
                if (mlrt_load_learning(path, atoi(argv[1]), learning) || mlrt_set_learning(&state, learning)) {
                    fprintf(stderr, "cannot read %s (%ld bytes expected)\n", path, 2L * MLRT_LEARNING_BYTES);
                    return 2;
                }
            }
"""
