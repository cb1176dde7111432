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
 * Defaults: the generated header's. The start pose is the model's (sct_phi_start, inside
 * the angle ranges; --phi0 replaces it), dt SCT_DT_DEFAULT, a law's param
 * sct_param_default (SCT_<LAW>_PARAM; --param replaces it).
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
#include <getopt.h>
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

/* What the command line asks for (defaults: the generated header's). */
typedef struct {
    const char *law_name, *precision, *in_path, *out_path;
    double dt, param;
    int have_param, rk4, write_states, realtime, use_limits;
    long repeat_last, every;
    sct_loop_state x;                                     /* the start state */
    double phidot_max[SCT_N], phi_min[SCT_N], phi_max[SCT_N];
} options_t;

enum {
    OPT_LAW = 256, OPT_PRECISION, OPT_DT, OPT_PARAM, OPT_INTEGRATOR, OPT_PHI0, OPT_QUAT0, OPT_PHIDOT_MAX,
    OPT_PHI_MIN, OPT_PHI_MAX, OPT_NO_LIMITS, OPT_REPEAT_LAST, OPT_EVERY, OPT_OUT, OPT_NO_STATE, OPT_REALTIME
};

static const struct option long_options[] = {
    {"help", no_argument, NULL, 'h'},
    {"law", required_argument, NULL, OPT_LAW},
    {"precision", required_argument, NULL, OPT_PRECISION},
    {"dt", required_argument, NULL, OPT_DT},
    {"param", required_argument, NULL, OPT_PARAM},
    {"integrator", required_argument, NULL, OPT_INTEGRATOR},
    {"phi0", required_argument, NULL, OPT_PHI0},
    {"quat0", required_argument, NULL, OPT_QUAT0},
    {"phidot-max", required_argument, NULL, OPT_PHIDOT_MAX},
    {"phi-min", required_argument, NULL, OPT_PHI_MIN},
    {"phi-max", required_argument, NULL, OPT_PHI_MAX},
    {"no-limits", no_argument, NULL, OPT_NO_LIMITS},
    {"repeat-last", required_argument, NULL, OPT_REPEAT_LAST},
    {"every", required_argument, NULL, OPT_EVERY},
    {"out", required_argument, NULL, OPT_OUT},
    {"no-state", no_argument, NULL, OPT_NO_STATE},
    {"realtime", no_argument, NULL, OPT_REALTIME},
    {NULL, 0, NULL, 0},
};

static void default_options(options_t *o)
{
    int k;
    memset(o, 0, sizeof *o);
    o->law_name = "sc_nullspace";
    o->precision = "double";
    o->dt = SCT_DT_DEFAULT;
    o->rk4 = 1;
    o->write_states = 1;
    o->use_limits = 1;
    o->every = 1;
    o->x.quat[0] = 1.0;
    for (k = 0; k < SCT_N; ++k) {
        o->x.phi[k] = sct_phi_start[k];
        o->phidot_max[k] = sct_phidot_max[k];
        o->phi_min[k] = sct_phi_min[k];
        o->phi_max[k] = sct_phi_max[k];
    }
}

/* The value of one option that takes one, into o. Returns 0, or EXIT_USAGE with the
 * reason on stderr. */
static int option_value(options_t *o, int c, const char *opt, const char *v)
{
    char *end = NULL;
    long n;
    double s;
    switch (c) {
    case OPT_LAW:
        o->law_name = v;
        return 0;
    case OPT_PRECISION:
        o->precision = v;
        return 0;
    case OPT_OUT:
        o->out_path = v;
        return 0;
    case OPT_DT:
        o->dt = strtod(v, &end);
        if (*end != '\0' || !(o->dt > 0.0) || !isfinite(o->dt)) {
            fprintf(stderr, "teleop_loop: --dt must be a positive number\n");
            return EXIT_USAGE;
        }
        return 0;
    case OPT_PARAM:
        o->param = strtod(v, &end);
        o->have_param = 1;
        if (*end != '\0' || !isfinite(o->param)) {
            fprintf(stderr, "teleop_loop: --param must be a finite number\n");
            return EXIT_USAGE;
        }
        return 0;
    case OPT_INTEGRATOR:
        if (strcmp(v, "rk4") != 0 && strcmp(v, "euler") != 0) {
            fprintf(stderr, "teleop_loop: --integrator must be rk4 or euler\n");
            return EXIT_USAGE;
        }
        o->rk4 = strcmp(v, "rk4") == 0;
        return 0;
    case OPT_PHI0:
        if (sct_parse_list(v, o->x.phi, SCT_N) != 0) {
            fprintf(stderr, "teleop_loop: --phi0 needs %d comma-separated finite numbers\n", SCT_N);
            return EXIT_USAGE;
        }
        return 0;
    case OPT_PHIDOT_MAX:
    case OPT_PHI_MIN:
    case OPT_PHI_MAX:
        if (sct_parse_list(v, c == OPT_PHIDOT_MAX ? o->phidot_max : c == OPT_PHI_MIN ? o->phi_min : o->phi_max,
                           SCT_N) != 0) {
            fprintf(stderr, "teleop_loop: %s needs %d comma-separated finite numbers\n", opt, SCT_N);
            return EXIT_USAGE;
        }
        return 0;
    case OPT_QUAT0:
        if (sct_parse_list(v, o->x.quat, 4) != 0) {
            fprintf(stderr, "teleop_loop: --quat0 needs 4 comma-separated finite numbers\n");
            return EXIT_USAGE;
        }
        s = o->x.quat[0] * o->x.quat[0] + o->x.quat[1] * o->x.quat[1] + o->x.quat[2] * o->x.quat[2] +
            o->x.quat[3] * o->x.quat[3];
        if (!(fabs(s - 1.0) <= SCT_QUAT_TOL)) {
            fprintf(stderr, "teleop_loop: --quat0 is not a unit quaternion\n");
            return EXIT_USAGE;
        }
        return 0;
    case OPT_REPEAT_LAST:
    case OPT_EVERY:
        n = strtol(v, &end, 10);
        if (*end != '\0' || n < (c == OPT_REPEAT_LAST ? 0 : 1)) {
            fprintf(stderr, "teleop_loop: %s needs a%s integer\n", opt,
                    c == OPT_REPEAT_LAST ? " non-negative" : " positive");
            return EXIT_USAGE;
        }
        *(c == OPT_REPEAT_LAST ? &o->repeat_last : &o->every) = n;
        return 0;
    default:
        return EXIT_USAGE;
    }
}

/* "--name" of the long option whose getopt_long value is val. */
static const char *option_name(int val, char buf[32])
{
    size_t k;
    for (k = 0; long_options[k].name != NULL; ++k) {
        if (long_options[k].val == val) {
            snprintf(buf, 32, "--%s", long_options[k].name);
            return buf;
        }
    }
    snprintf(buf, 32, "-%c", val);
    return buf;
}

/* The command line into o (getopt_long). Returns -1 to run, else the exit status (0 after
 * --help, EXIT_USAGE with the reason on stderr). */
static int parse_options(int argc, char **argv, options_t *o)
{
    int c, rc;
    char name[32];
    opterr = 0;   /* the messages below name the option */
    while ((c = getopt_long(argc, argv, ":h", long_options, NULL)) != -1) {
        switch (c) {
        case 'h':
            usage(stdout);
            return 0;
        case OPT_NO_LIMITS:
            o->use_limits = 0;
            break;
        case OPT_NO_STATE:
            o->write_states = 0;
            break;
        case OPT_REALTIME:
            o->realtime = 1;
            break;
        case ':':
            fprintf(stderr, "teleop_loop: option %s needs a value\n", option_name(optopt, name));
            return EXIT_USAGE;
        case '?':
            if (optopt >= OPT_LAW) {
                fprintf(stderr, "teleop_loop: option %s takes no value\n", option_name(optopt, name));
            } else if (optopt != 0) {
                fprintf(stderr, "teleop_loop: unknown option '-%c'\n", optopt);
            } else {
                fprintf(stderr, "teleop_loop: unknown option '%s'\n", argv[optind - 1]);
            }
            usage(stderr);
            return EXIT_USAGE;
        default:
            rc = option_value(o, c, option_name(c, name), optarg);
            if (rc != 0) {
                return rc;
            }
        }
    }
    if (argc - optind > 1) {
        fprintf(stderr, "teleop_loop: more than one command file\n");
        return EXIT_USAGE;
    }
    o->in_path = optind < argc ? argv[optind] : NULL;
    return -1;
}

/* The law's configuration from o, and the checks of the limits and the start. Returns 0,
 * or EXIT_USAGE with the reason on stderr. */
static int configure(options_t *o, sct_loop_config *law)
{
    int k;
    law->law = sct_loop_find_law(o->law_name);
    if (law->law < 0) {
        fprintf(stderr, "teleop_loop: '%s' is not a law (quat, phi, S, ell, param -> phidot, w0)\n", o->law_name);
        return EXIT_USAGE;
    }
    if (strcmp(o->precision, "double") != 0 && strcmp(o->precision, "float") != 0) {
        fprintf(stderr, "teleop_loop: --precision must be double or float\n");
        return EXIT_USAGE;
    }
    law->use_float = strcmp(o->precision, "float") == 0;
    law->rk4 = o->rk4;
    law->dt = o->dt;
    law->param = o->have_param ? o->param : sct_param_default[law->law];
    law->ell = 0.0;
    for (k = 0; k < 6; ++k) {
        law->S[k] = 0.0;
    }
    law->phidot_max = o->use_limits ? o->phidot_max : NULL;
    law->phi_min = o->use_limits ? o->phi_min : NULL;
    law->phi_max = o->use_limits ? o->phi_max : NULL;
    for (k = 0; k < SCT_N && o->use_limits; ++k) {
        if (!(o->phidot_max[k] > 0.0)) {
            fprintf(stderr, "teleop_loop: rate limit of joint %d must be positive, got %g\n", k + 1, o->phidot_max[k]);
            return EXIT_USAGE;
        }
        if (!(o->phi_min[k] < o->phi_max[k])) {
            fprintf(stderr, "teleop_loop: angle range of joint %d is empty: [%g, %g]\n", k + 1, o->phi_min[k],
                    o->phi_max[k]);
            return EXIT_USAGE;
        }
        if (!(o->x.phi[k] >= o->phi_min[k] && o->x.phi[k] <= o->phi_max[k])) {
            fprintf(stderr, "teleop_loop: start angle of joint %d, %g, is outside its range [%g, %g]\n", k + 1,
                    o->x.phi[k], o->phi_min[k], o->phi_max[k]);
            return EXIT_USAGE;
        }
    }
    return 0;
}

/* The command and state streams. Returns 0, or EXIT_USAGE with the reason on stderr. */
static int open_streams(const options_t *o, FILE **in, FILE **out)
{
    *in = stdin;
    *out = stdout;
    if (o->in_path != NULL && strcmp(o->in_path, "-") != 0) {
        *in = fopen(o->in_path, "r");
        if (*in == NULL) {
            fprintf(stderr, "teleop_loop: cannot open '%s': %s\n", o->in_path, strerror(errno));
            return EXIT_USAGE;
        }
    }
    if (o->out_path != NULL) {
        *out = fopen(o->out_path, "w");
        if (*out == NULL) {
            fprintf(stderr, "teleop_loop: cannot write '%s': %s\n", o->out_path, strerror(errno));
            if (*in != stdin) {
                fclose(*in);
            }
            return EXIT_USAGE;
        }
    }
    return 0;
}

/* The loop's running state: the time, counts, the last state name, the timings. */
typedef struct {
    double t;
    double phidot[SCT_N];
    long lineno, step_no, overruns, rate_limited;
    const char *last_state;
    timings_t tm;
    struct timespec next_tick;
} run_t;

/* The next command of in into law (S, ell) and *steps; 0 at the end of the commands, -1 on
 * a malformed line (the reason in msg), 1 otherwise. Blank and '#' lines are skipped; at the
 * end, --repeat-last holds the last command. */
static int next_command(FILE *in, options_t *o, sct_loop_config *law, run_t *r, int *have_command, long *steps,
                        char *msg, size_t msglen)
{
    static char line[MAX_LINE + 1];
    for (;;) {
        int got = sct_read_line(in, line, MAX_LINE);
        const char *p = line;
        if (got == SCT_LINE_EOF) {
            if (ferror(in)) {
                snprintf(msg, msglen, "read error");
                return -1;
            }
            if (o->repeat_last > 0 && *have_command) {
                *steps = o->repeat_last;
                o->repeat_last = 0;
                return 1;
            }
            return 0;
        }
        ++r->lineno;
        if (got == SCT_LINE_OVERLONG) {
            snprintf(msg, msglen, "longer than %d characters", MAX_LINE);
            return -1;
        }
        if (got == SCT_LINE_NUL) {
            snprintf(msg, msglen, "contains a NUL byte");
            return -1;
        }
        while (*p != '\0' && sct_is_space(*p)) {
            ++p;
        }
        if (*p == '\0' || *p == '#') {
            continue;
        }
        if (parse_command(line, law->S, &law->ell, steps, msg, msglen) != 0) {
            return -1;
        }
        *have_command = 1;
        return 1;
    }
}

/* Sleep to the next period (absolute deadlines). */
static void wait_tick(struct timespec *next_tick, double dt)
{
    next_tick->tv_nsec += (long)(dt * 1e9);
    while (next_tick->tv_nsec >= 1000000000L) {
        next_tick->tv_nsec -= 1000000000L;
        ++next_tick->tv_sec;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, next_tick, NULL) == EINTR) {
    }
}

/* steps control periods of the held command. Returns 0, or the state of a safe stop
 * (stop_state, the reason in msg). */
static int run_steps(const options_t *o, const sct_loop_config *law, sct_loop_state *x, run_t *r, long steps,
                     FILE *out, const char **stop_state, char *msg, size_t msglen)
{
    long s;
    for (s = 0; s < steps; ++s) {
        struct timespec t0, t1;
        sct_loop_result res;
        int st;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        st = sct_loop_step(law, x, &res);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        memcpy(r->phidot, res.phidot, sizeof r->phidot);
        record(&r->tm, elapsed_ns(&t0, &t1));
        if (elapsed_ns(&t0, &t1) > (long)(o->dt * 1e9)) {
            ++r->overruns;
        }
        if (st == SCT_LOOP_SAFE_STOP) {
            snprintf(msg, msglen, "step %ld: %s returned status %d (%s)", r->step_no + 1, o->law_name,
                     res.law_status, sct_status_string(res.law_status));
        } else if (st == SCT_LOOP_STALLED) {
            snprintf(msg, msglen, "step %ld: %s asks for more than %g times the rate limits (scale %.3g)",
                     r->step_no + 1, o->law_name, 1.0 / SCT_LOOP_MIN_SCALE, res.scale);
        } else if (st == SCT_LOOP_JOINT_LIMIT) {
            snprintf(msg, msglen, "step %ld: joint %d would leave its range [%g, %g]", r->step_no + 1,
                     res.joint + 1, o->phi_min[res.joint], o->phi_max[res.joint]);
        }
        if (st == SCT_LOOP_SAFE_STOP || st == SCT_LOOP_STALLED || st == SCT_LOOP_JOINT_LIMIT) {
            *stop_state = sct_loop_state_name(st);
            return st;
        }
        r->last_state = sct_loop_state_name(st);
        if (st == SCT_LOOP_RATE_LIMITED) {
            ++r->rate_limited;
        }
        ++r->step_no;
        r->t = (double)r->step_no * o->dt;
        if (o->write_states && r->step_no % o->every == 0) {
            write_state(out, r->t, x, r->phidot, r->last_state);
        }
        if (o->realtime) {
            wait_tick(&r->next_tick, o->dt);
        }
    }
    return 0;
}

/* Zero joint rates, the last state line, the reason on stderr (safe stop). */
static void safe_stop(run_t *r, const sct_loop_state *x, FILE *out, const char *stop_state, const char *msg)
{
    int k;
    for (k = 0; k < SCT_N; ++k) {
        r->phidot[k] = 0.0;   /* the commanded joint rates: stop */
    }
    if (r->lineno > 0 && strncmp(msg, "step ", 5) != 0) {
        fprintf(stderr, "teleop_loop: line %ld: %s; safe stop (joint rates zero) at t = %.6f s\n", r->lineno, msg,
                r->t);
    } else {
        fprintf(stderr, "teleop_loop: %s (command line %ld); safe stop (joint rates zero) at t = %.6f s\n", msg,
                r->lineno, r->t);
    }
    write_state(out, r->t, x, r->phidot, stop_state);
}

/* The commands of in, each held for its steps, until the end or a safe stop. Returns 0 or
 * EXIT_SAFE_STOP. */
static int run_loop(options_t *o, sct_loop_config *law, FILE *in, FILE *out, run_t *r)
{
    sct_loop_state *x = &o->x;
    int have_command = 0;
    clock_gettime(CLOCK_MONOTONIC, &r->next_tick);
    for (;;) {
        long steps = 0;
        char msg[160];
        const char *stop_state = "SAFE_STOP";
        int got = next_command(in, o, law, r, &have_command, &steps, msg, sizeof msg);
        if (got == 0) {
            break;
        }
        if (got < 0 || run_steps(o, law, x, r, steps, out, &stop_state, msg, sizeof msg) != 0) {
            safe_stop(r, x, out, stop_state, msg);
            return EXIT_SAFE_STOP;
        }
    }
    if (o->write_states && r->step_no % o->every != 0) {
        write_state(out, r->t, x, r->phidot, r->last_state);
    }
    return 0;
}

int main(int argc, char **argv)
{
    options_t o;
    sct_loop_config law;
    run_t r;
    FILE *in, *out;
    int rc;

    default_options(&o);
    rc = parse_options(argc, argv, &o);
    if (rc >= 0) {
        return rc;
    }
    rc = configure(&o, &law);
    if (rc == 0) {
        rc = open_streams(&o, &in, &out);
    }
    if (rc != 0) {
        return rc;
    }
    memset(&r, 0, sizeof r);
    r.last_state = "OK";
    if (o.write_states) {
        fprintf(out, "# t phi[1..%d] quat[w x y z] phidot[1..%d] status  (law %s, %s, dt %g, %s)\n", SCT_N, SCT_N,
                o.law_name, o.precision, o.dt, o.rk4 ? "rk4" : "euler");
        write_state(out, r.t, &o.x, r.phidot, "START");
    }
    rc = run_loop(&o, &law, in, out, &r);
    if (r.rate_limited > 0) {
        fprintf(stderr, "teleop_loop: %ld of %ld steps rate-limited\n", r.rate_limited, r.step_no);
    }
    if (out != stdout && fclose(out) != 0) {
        fprintf(stderr, "teleop_loop: error writing '%s'\n", o.out_path);
        rc = rc ? rc : EXIT_USAGE;
    }
    if (in != stdin) {
        fclose(in);
    }
    print_timing(&r.tm, o.law_name, o.precision, o.rk4, o.dt, r.overruns, o.realtime);
    free(r.tm.ns);
    return rc;
}
