/* sct_bench: time every function of the generated library (double precision).
 *
 *   sct_bench INPUT_DIR REPEATS MIN_MS [NAME...]
 *       For each function (all in the table, or the NAMEs given) reads
 *       INPUT_DIR/<name>.bin (rows of in_total float64: its inputs concatenated in
 *       declared order), calls it through sct_d_call (the public generic entry point, a
 *       switch to the checked wrapper sct_d_<name>) cycling over the rows, and prints
 *           <name> <calls per repeat> <ns/call of repeat 1> ... <ns/call of repeat R>
 *       Then, for each function, the same rows through its batch entry (sct_d_call_batch,
 *       every row in one call, the inputs split into the entry's row-major arrays once):
 *           batch:<name> <evaluations per repeat> <ns/evaluation of repeat 1> ...
 *       Repeats are interleaved across functions (repeat r of every function, then
 *       r + 1) so a change in machine load spreads over all of them. One untimed pass
 *       warms up each function; it also sizes the repeats to at least MIN_MS.
 *   sct_bench --list
 *       Prints "<name> <in_total> <out_total>" for every function of the library.
 *   sct_bench --dump INPUT_DIR NAME OUT
 *       Writes NAME's outputs for every row of INPUT_DIR/NAME.bin to OUT (rows of
 *       out_total float64 followed by the status as a float64).
 */
#include "bench_common.h"

#include <string.h>

#include "sc_teleop.h"

typedef struct {
    int index;
    const sct_function_info *info;
    double *in;
    long rows;
    long calls;
    double *ns;
    /* the batch entry's arrays: the rows' inputs split per input, the outputs, the work */
    double *b_in, *b_out, *work;
    const double *ins[64];
    double *outs[64];
    int *status;
    long batches;
    double *b_ns;
} job;

static double sink; /* the accumulator the timing loops feed, printed at the end */

static double run(const job *j, long calls, double *out)
{
    const int in_total = j->info->in_total;
    double acc = 0.0;
    long i, k = 0;
    for (i = 0; i < calls; ++i) {
        int st = sct_d_call(j->index, j->in + k * in_total, out);
        acc += out[0] + (double)st;
        if (++k == j->rows) {
            k = 0;
        }
    }
    return acc;
}

/* The rows split into the batch entry's arrays (once, untimed). */
static int prepare_batch(job *j)
{
    const sct_function_info *fi = j->info;
    long r, off = 0, work = sct_d_batch_work(j->index);
    int k, c, col = 0;
    j->b_in = (double *)malloc((size_t)(j->rows * fi->in_total) * sizeof(double));
    j->b_out = (double *)malloc((size_t)(j->rows * fi->out_total) * sizeof(double));
    j->work = (double *)malloc((size_t)work * sizeof(double));
    j->status = (int *)malloc((size_t)j->rows * sizeof(int));
    if (!j->b_in || !j->b_out || !j->work || !j->status || fi->n_in > 64 || fi->n_out > 64) {
        return 0;
    }
    for (k = 0; k < fi->n_in; col += fi->in_sizes[k], off += j->rows * fi->in_sizes[k], ++k) {
        j->ins[k] = j->b_in + off;
        for (r = 0; r < j->rows; ++r) {
            for (c = 0; c < fi->in_sizes[k]; ++c) {
                j->b_in[off + r * fi->in_sizes[k] + c] = j->in[r * fi->in_total + col + c];
            }
        }
    }
    for (k = 0, off = 0; k < fi->n_out; off += j->rows * fi->out_rows[k] * fi->out_cols[k], ++k) {
        j->outs[k] = j->b_out + off;
    }
    return 1;
}

/* `batches` calls of the batch entry on all rows */
static double run_batch(const job *j, long batches)
{
    double acc = 0.0;
    long i;
    for (i = 0; i < batches; ++i) {
        int st = sct_d_call_batch(j->index, j->rows, j->ins, j->outs, j->status, j->work, sct_d_batch_work(j->index));
        acc += j->b_out[0] + (double)st + (double)j->status[0];
    }
    return acc;
}

static int find(const char *name)
{
    int i;
    for (i = 0; i < SCT_N_FUNCTIONS; ++i) {
        if (strcmp(sct_functions[i].name, name) == 0) {
            return i;
        }
    }
    fprintf(stderr, "sct_bench: no function named %s\n", name);
    return -1;
}

static int load(job *j, int index, const char *dir)
{
    char path[4096];
    j->index = index;
    j->info = &sct_functions[index];
    snprintf(path, sizeof path, "%s/%s.bin", dir, j->info->name);
    j->rows = sctb_read_rows(path, j->info->in_total, &j->in);
    return j->rows > 0;
}

static int dump(const char *dir, const char *name, const char *outpath)
{
    job j;
    double out[4096];
    long r;
    FILE *f;
    int index = find(name);
    if (index < 0 || !load(&j, index, dir)) {
        return 2;
    }
    if (j.info->out_total > 4096) {
        fprintf(stderr, "sct_bench: %s has too many outputs\n", name);
        return 2;
    }
    f = fopen(outpath, "wb");
    if (!f) {
        fprintf(stderr, "sct_bench: cannot write %s\n", outpath);
        return 2;
    }
    for (r = 0; r < j.rows; ++r) {
        double st = (double)sct_d_call(index, j.in + r * j.info->in_total, out);
        fwrite(out, sizeof(double), (size_t)j.info->out_total, f);
        fwrite(&st, sizeof(double), 1, f);
    }
    fclose(f);
    free(j.in);
    return 0;
}

int main(int argc, char **argv)
{
    static double out[4096];
    job jobs[SCT_N_FUNCTIONS];
    int n_jobs = 0, repeats, i, r;
    double min_ms;
    if (argc == 2 && strcmp(argv[1], "--list") == 0) {
        for (i = 0; i < SCT_N_FUNCTIONS; ++i) {
            printf("%s %d %d\n", sct_functions[i].name, sct_functions[i].in_total, sct_functions[i].out_total);
        }
        return 0;
    }
    if (argc == 5 && strcmp(argv[1], "--dump") == 0) {
        return dump(argv[2], argv[3], argv[4]);
    }
    if (argc < 4) {
        fprintf(stderr, "usage: sct_bench INPUT_DIR REPEATS MIN_MS [NAME...] | --list | --dump INPUT_DIR NAME OUT\n");
        return 2;
    }
    repeats = atoi(argv[2]);
    min_ms = atof(argv[3]);
    if (repeats < 1) {
        fprintf(stderr, "sct_bench: REPEATS must be >= 1\n");
        return 2;
    }
    for (i = 0; i < (argc > 4 ? argc - 4 : SCT_N_FUNCTIONS); ++i) {
        int index = argc > 4 ? find(argv[4 + i]) : i;
        if (index < 0 || !load(&jobs[n_jobs], index, argv[1])) {
            return 2;
        }
        if (jobs[n_jobs].info->out_total > (int)(sizeof out / sizeof out[0])) {
            fprintf(stderr, "sct_bench: %s has too many outputs\n", jobs[n_jobs].info->name);
            return 2;
        }
        jobs[n_jobs].ns = (double *)calloc((size_t)repeats, sizeof(double));
        jobs[n_jobs].b_ns = (double *)calloc((size_t)repeats, sizeof(double));
        if (!prepare_batch(&jobs[n_jobs])) {
            fprintf(stderr, "sct_bench: no memory for the batch arrays of %s\n", jobs[n_jobs].info->name);
            return 2;
        }
        ++n_jobs;
    }
    for (i = 0; i < n_jobs; ++i) { /* warm-up pass, sizes the repeats */
        double t0 = sctb_now_ns();
        sink += run(&jobs[i], jobs[i].rows, out);
        jobs[i].calls = sctb_calls_per_repeat(sctb_now_ns() - t0, jobs[i].rows, min_ms);
        t0 = sctb_now_ns();
        sink += run_batch(&jobs[i], 1);
        jobs[i].batches = sctb_calls_per_repeat(sctb_now_ns() - t0, 1, min_ms);
    }
    for (r = 0; r < repeats; ++r) {
        for (i = 0; i < n_jobs; ++i) {
            double t0 = sctb_now_ns();
            sink += run(&jobs[i], jobs[i].calls, out);
            jobs[i].ns[r] = (sctb_now_ns() - t0) / (double)jobs[i].calls;
            t0 = sctb_now_ns();
            sink += run_batch(&jobs[i], jobs[i].batches);
            jobs[i].b_ns[r] = (sctb_now_ns() - t0) / (double)(jobs[i].batches * jobs[i].rows);
        }
    }
    for (i = 0; i < n_jobs; ++i) {
        printf("%s %ld", jobs[i].info->name, jobs[i].calls);
        for (r = 0; r < repeats; ++r) {
            printf(" %.3f", jobs[i].ns[r]);
        }
        printf("\n");
        printf("batch:%s %ld", jobs[i].info->name, jobs[i].batches * jobs[i].rows);
        for (r = 0; r < repeats; ++r) {
            printf(" %.3f", jobs[i].b_ns[r]);
        }
        printf("\n");
        free(jobs[i].ns);
        free(jobs[i].b_ns);
        free(jobs[i].in);
        free(jobs[i].b_in);
        free(jobs[i].b_out);
        free(jobs[i].work);
        free(jobs[i].status);
    }
    printf("# sink %.17g\n", sink);
    return 0;
}
