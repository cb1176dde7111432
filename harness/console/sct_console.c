/* sct_console: the WebAssembly module of the operator console (harness/console/sim.js).
 *
 * The generated double and float C (generated/) and the operator loop's step
 * (harness/c/sct_loop.c) compiled for wasm32 with nothing imported; this file adds the few
 * entry points the page needs on top of the generated API (sct_d_call, sct_status_string),
 * which the module exports as well. Data passes through one static scratch area of
 * SCT_CONSOLE_SCRATCH doubles: the page writes inputs there and reads results from there.
 */
#include "sct_loop.h"

#define SCT_CONSOLE_SCRATCH 4096

static double scratch[SCT_CONSOLE_SCRATCH];

/* The scratch area (SCT_CONSOLE_SCRATCH doubles, 8-byte aligned). */
double *sct_console_scratch(void)
{
    return scratch;
}

int sct_console_scratch_size(void)
{
    return SCT_CONSOLE_SCRATCH;
}

/* Joint count n of the model. */
int sct_console_n(void)
{
    return SCT_N;
}

int sct_console_n_functions(void)
{
    return SCT_N_FUNCTIONS;
}

/* Name of function k of the table (sct_functions), or 0 for a k out of range. */
const char *sct_console_function_name(int k)
{
    return k >= 0 && k < SCT_N_FUNCTIONS ? sct_functions[k].name : 0;
}

int sct_console_n_states(void)
{
    return SCT_LOOP_N_STATES;
}

/* Scalars out of function k, concatenated (sct_functions[k].out_total), or -1. */
int sct_console_out_total(int k)
{
    return k >= 0 && k < SCT_N_FUNCTIONS ? sct_functions[k].out_total : -1;
}

/* sct_loop_state_name: the name of a step state. */
const char *sct_console_state_name(int state)
{
    return sct_loop_state_name(state);
}

/* The model's limits, 3 n doubles: phidot_max, phi_min, phi_max (+-HUGE_VAL where none). */
const double *sct_console_limits(void)
{
    static double lim[3 * SCT_N];
    int k;
    for (k = 0; k < SCT_N; ++k) {
        lim[k] = sct_phidot_max[k];
        lim[SCT_N + k] = sct_phi_min[k];
        lim[2 * SCT_N + k] = sct_phi_max[k];
    }
    return lim;
}

/* One control period of sct_loop_step with the law of table index law, RK4, in double.
 *   cmd   = [S(6), ell, param, dt]
 *   state = [quat(4), phi(n)], updated when the step is taken
 *   out   = [phidot(n), w0(3), scale, law_status, joint]
 * limits != 0 applies the model's rate limits and angle ranges. Returns the step state. */
int sct_console_step(int law, int limits, const double *cmd, double *state, double *out)
{
    sct_loop_config c;
    sct_loop_state x;
    sct_loop_result r;
    int k, st;
    c.law = law;
    c.use_float = 0;
    c.rk4 = 1;
    for (k = 0; k < 6; ++k) {
        c.S[k] = cmd[k];
    }
    c.ell = cmd[6];
    c.param = cmd[7];
    c.dt = cmd[8];
    c.phidot_max = limits ? sct_phidot_max : NULL;
    c.phi_min = limits ? sct_phi_min : NULL;
    c.phi_max = limits ? sct_phi_max : NULL;
    for (k = 0; k < 4; ++k) {
        x.quat[k] = state[k];
    }
    for (k = 0; k < SCT_N; ++k) {
        x.phi[k] = state[4 + k];
    }
    st = sct_loop_step(&c, &x, &r);
    for (k = 0; k < 4; ++k) {
        state[k] = x.quat[k];
    }
    for (k = 0; k < SCT_N; ++k) {
        state[4 + k] = x.phi[k];
        out[k] = r.phidot[k];
    }
    for (k = 0; k < 3; ++k) {
        out[SCT_N + k] = r.w0[k];
    }
    out[SCT_N + 3] = r.scale;
    out[SCT_N + 4] = (double)r.law_status;
    out[SCT_N + 5] = (double)r.joint;
    return st;
}

/* The batch entries (sct_d_call_batch) for the target matrix's wasm32 row
 * (harness/targets/wasm.py): rows of concatenated inputs in the batch area, at most
 * sct_console_batch_rows(k) at a time, evaluated in one call; the area then holds per row
 * the outputs concatenated and the status. */
#define SCT_CONSOLE_BATCH 32768

static double batch_area[SCT_CONSOLE_BATCH];
static double batch_arrays[SCT_CONSOLE_BATCH];
static double batch_work[SCT_D_BATCH_WORK_MAX];
static int batch_status[SCT_CONSOLE_BATCH];

double *sct_console_batch_area(void)
{
    return batch_area;
}

/* The rows of function k one batch call takes, or -1 for a k out of range. */
int sct_console_batch_rows(int k)
{
    int in, out;
    if (k < 0 || k >= SCT_N_FUNCTIONS) {
        return -1;
    }
    in = sct_functions[k].in_total;
    out = sct_functions[k].out_total;
    return SCT_CONSOLE_BATCH / (in > out + 1 ? in : out + 1);
}

/* Rows 0..n-1 of the area (in_total each) through sct_d_call_batch; returns its status. */
int sct_console_batch(int k, int n)
{
    const sct_function_info *fi;
    const double *ins[64];
    double *outs[64];
    int j, r, c, off, st;
    if (n < 0 || n > sct_console_batch_rows(k)) {
        return SCT_E_BATCH;
    }
    fi = &sct_functions[k];
    for (j = 0, off = 0; j < fi->n_in; off += fi->in_sizes[j], ++j) {
        ins[j] = batch_arrays + n * off;
        for (r = 0; r < n; ++r) {
            for (c = 0; c < fi->in_sizes[j]; ++c) {
                batch_arrays[n * off + r * fi->in_sizes[j] + c] = batch_area[r * fi->in_total + off + c];
            }
        }
    }
    for (j = 0, off = 0; j < fi->n_out; off += fi->out_rows[j] * fi->out_cols[j], ++j) {
        outs[j] = batch_area + n * off;    /* the inputs are copied out: the area holds the outputs */
    }
    st = sct_d_call_batch(k, n, ins, outs, batch_status, batch_work, SCT_D_BATCH_WORK_MAX);
    if (st != SCT_OK) {
        return st;
    }
    /* outputs k as n rows each -> rows of out_total + status: through the arrays area */
    for (j = 0, off = 0; j < fi->n_out; off += fi->out_rows[j] * fi->out_cols[j], ++j) {
        int size = fi->out_rows[j] * fi->out_cols[j];
        for (r = 0; r < n; ++r) {
            for (c = 0; c < size; ++c) {
                batch_arrays[r * (fi->out_total + 1) + off + c] = outs[j][r * size + c];
            }
        }
    }
    for (r = 0; r < n; ++r) {
        batch_arrays[r * (fi->out_total + 1) + fi->out_total] = (double)batch_status[r];
    }
    for (r = 0; r < n * (fi->out_total + 1); ++r) {
        batch_area[r] = batch_arrays[r];
    }
    return SCT_OK;
}
