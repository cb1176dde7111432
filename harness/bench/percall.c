/* The per-call sct_d_sc_nullspace loop as a shared library (libsct_percall.so): `sc-teleop
 * bench` loads it with ctypes and times it in its own process, each repeat followed by one
 * Python API batch call, so that the batch target compares two timings taken at the same
 * moment of the machine (harness/bench/measure.py time_paired). The generated library in it
 * is built with the flag set's flags plus -fPIC, its symbols hidden (calls between its
 * functions bind directly, as in the static sct_bench). Not part of the generated library. */
#include "bench_common.h"
#include "sc_teleop.h"

#if defined(__GNUC__)
#define SCTB_EXPORT __attribute__((visibility("default")))
#else
#define SCTB_EXPORT
#endif

void sctb_ours_sc_nullspace(const double *x, double *phidot);

/* the width of an input row: quat, phi, S, ell, eps (pin_baseline.cpp's rows) */
SCTB_EXPORT int sctb_percall_row(void);
/* ns per call of `calls` calls of sct_d_sc_nullspace, cycling the n_rows rows of `rows` */
SCTB_EXPORT double sctb_percall_ns(const double *rows, long n_rows, long calls);

static volatile double sink;

int sctb_percall_row(void)
{
    return 12 + SCT_N;
}

double sctb_percall_ns(const double *rows, long n_rows, long calls)
{
    double phidot[SCT_N], acc = 0.0, t0;
    long i, k = 0;
    const long width = 12 + SCT_N;
    if (rows == NULL || n_rows < 1 || calls < 1) {
        return -1.0;
    }
    t0 = sctb_now_ns();
    for (i = 0; i < calls; ++i) {
        sctb_ours_sc_nullspace(rows + k * width, phidot);
        acc += phidot[0];
        if (++k == n_rows) {
            k = 0;
        }
    }
    t0 = sctb_now_ns() - t0;
    sink = sink + acc;
    return t0 / (double)calls;
}
