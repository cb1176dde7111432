/* Shared by the sc-teleop benchmark programs (C and C++): monotonic clock, binary input
 * files, the timing loop's bookkeeping. Not part of the generated library. */
#ifndef SCT_BENCH_COMMON_H
#define SCT_BENCH_COMMON_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 199309L
#endif
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static inline double sctb_now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

/* A file of little-endian float64 values, rows of `cols` numbers. Returns the row count
 * (0 on error, with a message on stderr); *data is malloc'ed. */
static inline long sctb_read_rows(const char *path, int cols, double **data)
{
    FILE *f = fopen(path, "rb");
    long bytes, rows;
    *data = NULL;
    if (!f) {
        fprintf(stderr, "cannot open %s\n", path);
        return 0;
    }
    fseek(f, 0, SEEK_END);
    bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    if (cols <= 0 || bytes <= 0 || bytes % (long)(sizeof(double) * (size_t)cols) != 0) {
        fprintf(stderr, "%s: %ld bytes is not a whole number of %d-double rows\n", path, bytes, cols);
        fclose(f);
        return 0;
    }
    rows = bytes / (long)(sizeof(double) * (size_t)cols);
    *data = (double *)malloc((size_t)bytes);
    if (!*data || fread(*data, 1, (size_t)bytes, f) != (size_t)bytes) {
        fprintf(stderr, "%s: read failed\n", path);
        free(*data);
        *data = NULL;
        rows = 0;
    }
    fclose(f);
    return rows;
}

/* Number of calls per timed repeat: whole passes over the inputs, at least min_ms long
 * judging by one pass that took pass_ns. */
static inline long sctb_calls_per_repeat(double pass_ns, long n_inputs, double min_ms)
{
    long passes = 1;
    if (pass_ns > 0.0 && min_ms > 0.0) {
        passes = (long)(min_ms * 1e6 / pass_ns) + 1;
    }
    return passes * n_inputs;
}

#endif
