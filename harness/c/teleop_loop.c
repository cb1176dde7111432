/* teleop_loop: a fixed-rate teleoperation loop over the generated laws.
 *
 *   teleop_loop [options] [COMMANDS|-]
 *
 * Reads operator commands, one per line, from COMMANDS (or stdin):
 *
 *       S1 S2 S3 S4 S5 S6 l [steps]
 *
 * S the end-effector command screw [v; w] (inertial frame; normalized here, S = 0 holds
 * the arm still), l the magnitude (xdot = l S), steps how many control periods the command
 * is held (a positive integer, default 1). Blank lines and lines starting with '#' are
 * skipped. Every control period of length dt is one sct_loop_step (sct_loop.h: the law,
 * RK4 or Euler over the zero-momentum state quat, phi, the rate limits and the angle
 * ranges), and the loop writes state lines "t phi[1..n] quat[w x y z] phidot[1..n] state"
 * (stdout or --out), state OK or RATE_LIMITED (phidot scaled uniformly to the rate limits:
 * the end effector keeps its line, slower). The state is kept in double; --precision float
 * evaluates the law in float (sct_f_*).
 *
 * Limits: the model's (sct_phidot_max, sct_phi_min, sct_phi_max of the generated code);
 * --phidot-max, --phi-min, --phi-max replace them (n comma-separated numbers each),
 * --no-limits drops them. A start angle outside its range is a usage error.
 *
 * Safe stop: a malformed command (wrong count of numbers, a token that is not a number, a
 * non-finite value, a bad step count, an over-long line, a NUL byte; lines and numbers are
 * read by sct_parse, like sct_harness's), a law status other than SCT_OK (state
 * "SAFE_STOP"), a step that would take a joint out of its range (state "JOINT_LIMIT") or
 * whose law asks for more than 1/SCT_LOOP_MIN_SCALE times the rate limits (state "STALLED")
 * sets the joint rates to zero, writes a last state line with that state, names the line
 * or the joint on stderr, and exits with status 3. Usage errors exit with status 2.
 *
 * At the end the per-step execution time (law evaluations + integration, measured with
 * clock_gettime(CLOCK_MONOTONIC), I/O excluded) is printed on stderr: min, median, p99,
 * max, mean over all steps. --repeat-last N holds the last command for N more steps (for
 * timing statistics over >= 1e5 steps); --realtime sleeps to the period (clock_nanosleep,
 * absolute deadlines) and counts overruns.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sc_teleop.h"
#include "sct_loop.h"
#include "sct_parse.h"

#define MAX_LINE 4096
#define EXIT_USAGE 2
#define EXIT_SAFE_STOP 3

static void usage(FILE *f)
{
    fprintf(f,
            "usage: teleop_loop [--law NAME] [--precision double|float] [--dt SECONDS]\n"
            "                   [--param P] [--integrator rk4|euler] [--phi0 a,b,...] [--quat0 w,x,y,z]\n"
            "                   [--phidot-max a,b,...] [--phi-min a,b,...] [--phi-max a,b,...] [--no-limits]\n"
            "                   [--repeat-last N] [--every K] [--out FILE] [--no-state] [--realtime]\n"
            "                   [COMMANDS|-]\n"
            "commands: one per line, \"S1 S2 S3 S4 S5 S6 l [steps]\"\n");
}

static void write_state(FILE *f, double t, const sct_loop_state *x, const double phidot[SCT_N], const char *status)
{
    int k;
    fprintf(f, "%.9f", t);
    for (k = 0; k < SCT_N; ++k) {
        fprintf(f, " %.17g", x->phi[k]);
    }
    for (k = 0; k < 4; ++k) {
        fprintf(f, " %.17g", x->quat[k]);
    }
    for (k = 0; k < SCT_N; ++k) {
        fprintf(f, " %.17g", phidot[k]);
    }
    fprintf(f, " %s\n", status);
}

/* Parse "S1..S6 l [steps]". Returns 0, or -1 with a reason in msg. */
static int parse_command(const char *line, double S[6], double *ell, long *steps, char *msg, size_t msglen)
{
    double v[8];
    const char *bad = NULL;
    char tok[SCT_EXCERPT + 1];
    int count = sct_parse_numbers(line, v, 8, &bad);
    if (count < 0) {
        snprintf(msg, msglen, "not a number: '%s'", sct_token_excerpt(bad, tok));
        return -1;
    }
    if (count != 7 && count != 8) {
        snprintf(msg, msglen, "expected 7 or 8 numbers (S1..S6 l [steps]), got %d", count);
        return -1;
    }
    {
        int k;
        double n2 = 0.0;
        for (k = 0; k < 7; ++k) {
            if (!isfinite(v[k])) {
                snprintf(msg, msglen, "non-finite value in field %d", k + 1);
                return -1;
            }
        }
        for (k = 0; k < 6; ++k) {
            n2 += v[k] * v[k];
        }
        if (!isfinite(n2)) {
            snprintf(msg, msglen, "|S| overflows");
            return -1;
        }
        for (k = 0; k < 6; ++k) {
            S[k] = n2 > 0.0 ? v[k] / sqrt(n2) : 0.0;
        }
        *ell = v[6];
    }
    *steps = 1;
    if (count == 8) {
        if (!(v[7] >= 1.0 && v[7] <= 1e12 && floor(v[7]) == v[7])) {
            snprintf(msg, msglen, "steps must be a positive integer");
            return -1;
        }
        *steps = (long)v[7];
    }
    return 0;
}

static int cmp_long(const void *a, const void *b)
{
    long x = *(const long *)a, y = *(const long *)b;
    return (x > y) - (x < y);
}

typedef struct {
    long *ns;
    size_t n, cap;
    int overflow;
} timings_t;

static void record(timings_t *t, long ns)
{
    if (t->n == t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 65536;
        long *p = (long *)realloc(t->ns, cap * sizeof *p);
        if (p == NULL) {
            t->overflow = 1;
            return;
        }
        t->ns = p;
        t->cap = cap;
    }
    t->ns[t->n++] = ns;
}

static long elapsed_ns(const struct timespec *a, const struct timespec *b)
{
    return (long)(b->tv_sec - a->tv_sec) * 1000000000L + (b->tv_nsec - a->tv_nsec);
}

static void print_timing(timings_t *t, const char *law, const char *precision, int rk4, double dt,
                         long overruns, int realtime)
{
    size_t n = t->n;
    double mean = 0.0;
    size_t k;
    if (n == 0) {
        fprintf(stderr, "teleop_loop: no steps timed\n");
        return;
    }
    qsort(t->ns, n, sizeof *t->ns, cmp_long);
    for (k = 0; k < n; ++k) {
        mean += (double)t->ns[k];
    }
    mean /= (double)n;
    fprintf(stderr, "teleop_loop: %s (%s), %s, dt = %g s: per-step execution time over %lu steps%s\n", law,
            precision, rk4 ? "RK4 (4 law evaluations per step)" : "Euler (1 law evaluation per step)", dt,
            (unsigned long)n, t->overflow ? " (timing buffer full: later steps not recorded)" : "");
    fprintf(stderr, "| min | median | p99 | max | mean | overruns of dt |\n");
    fprintf(stderr, "|---:|---:|---:|---:|---:|---:|\n");
    fprintf(stderr, "| %.2f us | %.2f us | %.2f us | %.2f us | %.2f us | %ld%s |\n", (double)t->ns[0] / 1e3,
            (double)t->ns[(n - 1) / 2] / 1e3, (double)t->ns[(size_t)((double)(n - 1) * 0.99)] / 1e3,
            (double)t->ns[n - 1] / 1e3, mean / 1e3, overruns, realtime ? "" : " (not paced)");
}

int main(int argc, char **argv)
{
    static char line[MAX_LINE + 1];
    const char *law_name = "sc_nullspace", *precision = "double", *in_path = NULL, *out_path = NULL;
    double dt = 0.01, param = 0.0, t = 0.0;
    int have_param = 0, rk4 = 1, write_states = 1, realtime = 0, a, k, rc = 0;
    long repeat_last = 0, every = 1, lineno = 0, step_no = 0, overruns = 0;
    FILE *in = stdin, *out = stdout;
    sct_loop_config law;
    sct_loop_state x;
    sct_loop_result res;
    double phidot[SCT_N], phidot_max[SCT_N], phi_min[SCT_N], phi_max[SCT_N];
    int use_limits = 1;
    timings_t tm = {NULL, 0, 0, 0};
    struct timespec next_tick;
    int have_command = 0;
    const char *stop_state = "SAFE_STOP", *last_state = "OK";
    long rate_limited = 0;

    x.quat[0] = 1.0;
    x.quat[1] = x.quat[2] = x.quat[3] = 0.0;
    for (k = 0; k < SCT_N; ++k) {
        x.phi[k] = 0.5;
        phidot[k] = 0.0;
        phidot_max[k] = sct_phidot_max[k];
        phi_min[k] = sct_phi_min[k];
        phi_max[k] = sct_phi_max[k];
    }
    for (a = 1; a < argc; ++a) {
        const char *o = argv[a];
        const char *v = a + 1 < argc ? argv[a + 1] : NULL;
        char *end = NULL;
        if (strcmp(o, "--help") == 0 || strcmp(o, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(o, "--no-state") == 0) {
            write_states = 0;
        } else if (strcmp(o, "--realtime") == 0) {
            realtime = 1;
        } else if (strcmp(o, "--no-limits") == 0) {
            use_limits = 0;
        } else if (o[0] == '-' && o[1] == '-' && v == NULL) {
            fprintf(stderr, "teleop_loop: option %s needs a value\n", o);
            return EXIT_USAGE;
        } else if (strcmp(o, "--law") == 0) {
            law_name = argv[++a];
        } else if (strcmp(o, "--precision") == 0) {
            precision = argv[++a];
        } else if (strcmp(o, "--dt") == 0) {
            dt = strtod(argv[++a], &end);
            if (*end != '\0' || !(dt > 0.0) || !isfinite(dt)) {
                fprintf(stderr, "teleop_loop: --dt must be a positive number\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--param") == 0) {
            param = strtod(argv[++a], &end);
            have_param = 1;
            if (*end != '\0' || !isfinite(param)) {
                fprintf(stderr, "teleop_loop: --param must be a finite number\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--integrator") == 0) {
            ++a;
            if (strcmp(argv[a], "rk4") == 0) {
                rk4 = 1;
            } else if (strcmp(argv[a], "euler") == 0) {
                rk4 = 0;
            } else {
                fprintf(stderr, "teleop_loop: --integrator must be rk4 or euler\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--phi0") == 0) {
            if (sct_parse_list(argv[++a], x.phi, SCT_N) != 0) {
                fprintf(stderr, "teleop_loop: --phi0 needs %d comma-separated finite numbers\n", SCT_N);
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--phidot-max") == 0 || strcmp(o, "--phi-min") == 0 || strcmp(o, "--phi-max") == 0) {
            double *dst = o[4] == 'd' ? phidot_max : o[6] == 'i' ? phi_min : phi_max;
            if (sct_parse_list(argv[++a], dst, SCT_N) != 0) {
                fprintf(stderr, "teleop_loop: %s needs %d comma-separated finite numbers\n", o, SCT_N);
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--quat0") == 0) {
            double s;
            if (sct_parse_list(argv[++a], x.quat, 4) != 0) {
                fprintf(stderr, "teleop_loop: --quat0 needs 4 comma-separated finite numbers\n");
                return EXIT_USAGE;
            }
            s = x.quat[0] * x.quat[0] + x.quat[1] * x.quat[1] + x.quat[2] * x.quat[2] + x.quat[3] * x.quat[3];
            if (!(fabs(s - 1.0) <= SCT_QUAT_TOL)) {
                fprintf(stderr, "teleop_loop: --quat0 is not a unit quaternion\n");
                return EXIT_USAGE;
            }
        } else if (strcmp(o, "--repeat-last") == 0 || strcmp(o, "--every") == 0) {
            long n = strtol(argv[++a], &end, 10);
            if (*end != '\0' || n < (o[2] == 'r' ? 0 : 1)) {
                fprintf(stderr, "teleop_loop: %s needs a%s integer\n", o, o[2] == 'r' ? " non-negative" : " positive");
                return EXIT_USAGE;
            }
            if (o[2] == 'r') {
                repeat_last = n;
            } else {
                every = n;
            }
        } else if (strcmp(o, "--out") == 0) {
            out_path = argv[++a];
        } else if (o[0] == '-' && o[1] != '\0') {
            fprintf(stderr, "teleop_loop: unknown option '%s'\n", o);
            usage(stderr);
            return EXIT_USAGE;
        } else if (in_path == NULL) {
            in_path = o;
        } else {
            fprintf(stderr, "teleop_loop: more than one command file\n");
            return EXIT_USAGE;
        }
    }
    law.law = sct_loop_find_law(law_name);
    if (law.law < 0) {
        fprintf(stderr, "teleop_loop: '%s' is not a law (quat, phi, S, ell, param -> phidot, w0)\n", law_name);
        return EXIT_USAGE;
    }
    if (strcmp(precision, "double") != 0 && strcmp(precision, "float") != 0) {
        fprintf(stderr, "teleop_loop: --precision must be double or float\n");
        return EXIT_USAGE;
    }
    law.use_float = strcmp(precision, "float") == 0;
    law.rk4 = rk4;
    law.dt = dt;
    law.param = have_param ? param : strcmp(law_name, "sc_nullspace") == 0 ? 0.01 : strcmp(law_name, "dls") == 0 ? 0.05 : 0.0;
    law.ell = 0.0;
    for (k = 0; k < 6; ++k) {
        law.S[k] = 0.0;
    }
    law.phidot_max = use_limits ? phidot_max : NULL;
    law.phi_min = use_limits ? phi_min : NULL;
    law.phi_max = use_limits ? phi_max : NULL;
    for (k = 0; k < SCT_N && use_limits; ++k) {
        if (!(phidot_max[k] > 0.0)) {
            fprintf(stderr, "teleop_loop: rate limit of joint %d must be positive, got %g\n", k + 1, phidot_max[k]);
            return EXIT_USAGE;
        }
        if (!(phi_min[k] < phi_max[k])) {
            fprintf(stderr, "teleop_loop: angle range of joint %d is empty: [%g, %g]\n", k + 1, phi_min[k], phi_max[k]);
            return EXIT_USAGE;
        }
        if (!(x.phi[k] >= phi_min[k] && x.phi[k] <= phi_max[k])) {
            fprintf(stderr, "teleop_loop: start angle of joint %d, %g, is outside its range [%g, %g]\n", k + 1,
                    x.phi[k], phi_min[k], phi_max[k]);
            return EXIT_USAGE;
        }
    }
    if (in_path != NULL && strcmp(in_path, "-") != 0) {
        in = fopen(in_path, "r");
        if (in == NULL) {
            fprintf(stderr, "teleop_loop: cannot open '%s': %s\n", in_path, strerror(errno));
            return EXIT_USAGE;
        }
    }
    if (out_path != NULL) {
        out = fopen(out_path, "w");
        if (out == NULL) {
            fprintf(stderr, "teleop_loop: cannot write '%s': %s\n", out_path, strerror(errno));
            return EXIT_USAGE;
        }
    }
    if (write_states) {
        fprintf(out, "# t phi[1..%d] quat[w x y z] phidot[1..%d] status  (law %s, %s, dt %g, %s)\n", SCT_N, SCT_N,
                law_name, precision, dt, rk4 ? "rk4" : "euler");
        write_state(out, t, &x, phidot, "START");
    }
    clock_gettime(CLOCK_MONOTONIC, &next_tick);

    for (;;) {
        long steps = 0, s;
        char msg[160];
        int got = sct_read_line(in, line, MAX_LINE);
        if (got != SCT_LINE_EOF) {
            const char *p = line;
            ++lineno;
            if (got == SCT_LINE_OVERLONG) {
                snprintf(msg, sizeof msg, "longer than %d characters", MAX_LINE);
                goto safe_stop;
            }
            if (got == SCT_LINE_NUL) {
                snprintf(msg, sizeof msg, "contains a NUL byte");
                goto safe_stop;
            }
            while (*p != '\0' && sct_is_space(*p)) {
                ++p;
            }
            if (*p == '\0' || *p == '#') {
                continue;
            }
            if (parse_command(line, law.S, &law.ell, &steps, msg, sizeof msg) != 0) {
                goto safe_stop;
            }
            have_command = 1;
        } else if (ferror(in)) {
            snprintf(msg, sizeof msg, "read error");
            goto safe_stop;
        } else if (repeat_last > 0 && have_command) {
            steps = repeat_last;
            repeat_last = 0;
        } else {
            break;
        }
        for (s = 0; s < steps; ++s) {
            struct timespec t0, t1;
            int st;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            st = sct_loop_step(&law, &x, &res);
            clock_gettime(CLOCK_MONOTONIC, &t1);
            memcpy(phidot, res.phidot, sizeof phidot);
            record(&tm, elapsed_ns(&t0, &t1));
            if (elapsed_ns(&t0, &t1) > (long)(dt * 1e9)) {
                ++overruns;
            }
            if (st == SCT_LOOP_SAFE_STOP) {
                snprintf(msg, sizeof msg, "step %ld: %s returned status %d (%s)", step_no + 1, law_name,
                         res.law_status, sct_status_string(res.law_status));
                stop_state = sct_loop_state_name(st);
                goto safe_stop;
            }
            if (st == SCT_LOOP_STALLED) {
                snprintf(msg, sizeof msg, "step %ld: %s asks for more than %g times the rate limits (scale %.3g)",
                         step_no + 1, law_name, 1.0 / SCT_LOOP_MIN_SCALE, res.scale);
                stop_state = sct_loop_state_name(st);
                goto safe_stop;
            }
            if (st == SCT_LOOP_JOINT_LIMIT) {
                snprintf(msg, sizeof msg, "step %ld: joint %d would leave its range [%g, %g]", step_no + 1,
                         res.joint + 1, phi_min[res.joint], phi_max[res.joint]);
                stop_state = sct_loop_state_name(st);
                goto safe_stop;
            }
            last_state = sct_loop_state_name(st);
            if (st == SCT_LOOP_RATE_LIMITED) {
                ++rate_limited;
            }
            ++step_no;
            t = (double)step_no * dt;
            if (write_states && step_no % every == 0) {
                write_state(out, t, &x, phidot, last_state);
            }
            if (realtime) {
                next_tick.tv_nsec += (long)(dt * 1e9);
                while (next_tick.tv_nsec >= 1000000000L) {
                    next_tick.tv_nsec -= 1000000000L;
                    ++next_tick.tv_sec;
                }
                while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next_tick, NULL) == EINTR) {
                }
            }
        }
        continue;
    safe_stop:
        for (k = 0; k < SCT_N; ++k) {
            phidot[k] = 0.0;   /* the commanded joint rates: stop */
        }
        if (lineno > 0 && strncmp(msg, "step ", 5) != 0) {
            fprintf(stderr, "teleop_loop: line %ld: %s; safe stop (joint rates zero) at t = %.6f s\n", lineno, msg, t);
        } else {
            fprintf(stderr, "teleop_loop: %s (command line %ld); safe stop (joint rates zero) at t = %.6f s\n", msg,
                    lineno, t);
        }
        write_state(out, t, &x, phidot, stop_state);
        rc = EXIT_SAFE_STOP;
        break;
    }
    if (write_states && rc == 0 && step_no % every != 0) {
        write_state(out, t, &x, phidot, last_state);
    }
    if (rate_limited > 0) {
        fprintf(stderr, "teleop_loop: %ld of %ld steps rate-limited\n", rate_limited, step_no);
    }
    if (out != stdout && fclose(out) != 0) {
        fprintf(stderr, "teleop_loop: error writing '%s'\n", out_path);
        rc = rc ? rc : EXIT_USAGE;
    }
    if (in != stdin) {
        fclose(in);
    }
    print_timing(&tm, law_name, precision, rk4, dt, overruns, realtime);
    free(tm.ns);
    return rc;
}
