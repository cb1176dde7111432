/* sct_bench: time every function of the generated library (double precision).
 *
 *   sct_bench INPUT_DIR REPEATS MIN_MS [NAME...]
 *       For each function (all in the table, or the NAMEs given) reads
 *       INPUT_DIR/<name>.bin (rows of in_total float64: its inputs concatenated in
 *       declared order), calls it through sct_d_call (the public generic entry point, a
 *       switch to the checked wrapper sct_d_<name>) cycling over the rows, and prints
 *           <name> <calls per repeat> <ns/call of repeat 1> ... <ns/call of repeat R>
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
        ++n_jobs;
    }
    for (i = 0; i < n_jobs; ++i) { /* warm-up pass, sizes the repeats */
        double t0 = sctb_now_ns();
        sink += run(&jobs[i], jobs[i].rows, out);
        jobs[i].calls = sctb_calls_per_repeat(sctb_now_ns() - t0, jobs[i].rows, min_ms);
    }
    for (r = 0; r < repeats; ++r) {
        for (i = 0; i < n_jobs; ++i) {
            double t0 = sctb_now_ns();
            sink += run(&jobs[i], jobs[i].calls, out);
            jobs[i].ns[r] = (sctb_now_ns() - t0) / (double)jobs[i].calls;
        }
    }
    for (i = 0; i < n_jobs; ++i) {
        printf("%s %ld", jobs[i].info->name, jobs[i].calls);
        for (r = 0; r < repeats; ++r) {
            printf(" %.3f", jobs[i].ns[r]);
        }
        printf("\n");
        free(jobs[i].ns);
        free(jobs[i].in);
    }
    printf("# sink %.17g\n", sink);
    return 0;
}
