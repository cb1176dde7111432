/* The firmware's evaluation loop: every function of the generated library, called through
 * the generic SCT_FN(call)(index, in, out) of the precision the build selects (SCT_FLOAT:
 * sct_f_call, else sct_d_call), on the embedded input rows (fw_inputs.h).
 *
 * Output over semihosting, one line per item, hex of the IEEE bits (exact, no printf):
 *   "F <index>"                        before the rows of a function
 *   "<status> <out_0> ... <out_k-1>"   one row: status, then the out_total outputs
 *   "S <index> <bytes>"                the deepest stack any of its calls used, measured
 *                                      by painting the stack below the call site
 *   "B <index> <count>"                output values (and statuses) of the batch entry,
 *                                      SCT_FN(call_batch) on blocks of FW_BATCH_ROWS rows,
 *                                      whose bits differ from the per-call function's
 *   "E"                                the end
 *
 * Built with -DFW_COUNT=K it instead calls each function on the first K rows (and once
 * with the out-of-range index SCT_N_FUNCTIONS, the dispatch alone), each call bracketed
 * by fw_mark() calls; harness/targets/firmware.py counts the instructions executed
 * between two marks outside main and fw_mark, in qemu's execution trace. */
#include <string.h>

#include "fw_inputs.h"
#include "fw_semihost.h"
#include "sc_teleop.h"

/* the largest in_total / out_total of any function */
#define FW_MAX_IO 512
/* the stack painted below the call site before each function's calls */
#define FW_PAINT_WORDS 8192u
#define FW_PATTERN 0xA5C3E10Fu

static sct_real in[FW_MAX_IO];
static sct_real out[FW_MAX_IO];
volatile int fw_sink;

__attribute__((noinline, noipa)) void fw_mark(void)
{
    __asm__ volatile("" ::: "memory");
}

static inline __attribute__((always_inline)) uint32_t *stack_pointer(void)
{
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

static int load_row(unsigned f, unsigned r)
{
    unsigned k = fw_in_total[f];
    if (k > FW_MAX_IO || (int)k != sct_functions[f].in_total || sct_functions[f].out_total > FW_MAX_IO) {
        fw_puts("ERROR input size mismatch\n");
        return 1;
    }
    memcpy(in, fw_inputs[f] + (unsigned long)r * k, k * sizeof(sct_real));
    return 0;
}

#if defined(FW_COUNT)

int main(void)
{
    if (fw_n_functions != SCT_N_FUNCTIONS)
        return 1;
    unsigned rows = fw_n_rows < FW_COUNT ? fw_n_rows : FW_COUNT;
    for (unsigned f = 0; f < SCT_N_FUNCTIONS; ++f)
        for (unsigned r = 0; r < rows; ++r) {
            if (load_row(f, r))
                return 1;
            fw_mark();
            int st = SCT_FN(call)((int)f, in, out);
            fw_mark();
            fw_sink = st;
        }
    fw_mark();
    int st = SCT_FN(call)(SCT_N_FUNCTIONS, in, out);
    fw_mark();
    fw_sink = st;
    fw_puts("E\n");
    return 0;
}

#else

/* rows per call of the batch entry, and its arrays: input k (output k) of the rows at
 * batch_in + FW_BATCH_ROWS * (offset of k in the row) */
#define FW_BATCH_ROWS 64
static sct_real batch_in[FW_BATCH_ROWS * FW_MAX_IO];
static sct_real batch_out[FW_BATCH_ROWS * FW_MAX_IO];
static int batch_status[FW_BATCH_ROWS];
#if defined(SCT_FLOAT)
#define FW_BATCH_WORK SCT_F_BATCH_WORK_MAX
#else
#define FW_BATCH_WORK SCT_D_BATCH_WORK_MAX
#endif
static sct_real batch_work[FW_BATCH_WORK];

/* The values (and statuses) of function f's batch entry on every row, in blocks of
 * FW_BATCH_ROWS, that differ from the per-call function's on the same row (its bits, or the
 * row's status); -1 if the batch entry refused the call. */
static long batch_differences(unsigned f)
{
    const sct_function_info *fi = &sct_functions[f];
    const sct_real *ins[FW_MAX_IO];
    sct_real *outs[FW_MAX_IO];
    long differ = 0;
    for (unsigned r0 = 0; r0 < fw_n_rows; r0 += FW_BATCH_ROWS) {
        unsigned m = fw_n_rows - r0 < FW_BATCH_ROWS ? fw_n_rows - r0 : FW_BATCH_ROWS;
        unsigned off = 0;
        for (int k = 0; k < fi->n_in; off += (unsigned)fi->in_sizes[k], ++k) {
            ins[k] = batch_in + FW_BATCH_ROWS * off;
            for (unsigned r = 0; r < m; ++r) {
                if (load_row(f, r0 + r))
                    return -1;
                memcpy(batch_in + FW_BATCH_ROWS * off + r * (unsigned)fi->in_sizes[k], in + off,
                       (unsigned)fi->in_sizes[k] * sizeof(sct_real));
            }
        }
        off = 0;
        for (int k = 0; k < fi->n_out; off += (unsigned)(fi->out_rows[k] * fi->out_cols[k]), ++k)
            outs[k] = batch_out + FW_BATCH_ROWS * off;
        if (SCT_FN(call_batch)((int)f, (long)m, ins, outs, batch_status, batch_work, FW_BATCH_WORK) != SCT_OK)
            return -1;
        for (unsigned r = 0; r < m; ++r) {
            if (load_row(f, r0 + r))
                return -1;
            int st = SCT_FN(call)((int)f, in, out);
            off = 0;
            for (int k = 0; k < fi->n_out; ++k) {
                unsigned size = (unsigned)(fi->out_rows[k] * fi->out_cols[k]);
                for (unsigned j = 0; j < size; ++j)      /* a value differs, or its row's status */
                    differ += st != batch_status[r] || memcmp(outs[k] + r * size + j, out + off + j, sizeof(sct_real)) != 0;
                off += size;
            }
        }
    }
    return differ;
}

int main(void)
{
    if (fw_n_functions != SCT_N_FUNCTIONS) {
        fw_puts("ERROR function count mismatch\n");
        return 1;
    }
    for (unsigned f = 0; f < SCT_N_FUNCTIONS; ++f) {
        uint32_t *top = stack_pointer();
        uint32_t *bottom = top - FW_PAINT_WORDS;
        for (volatile uint32_t *p = bottom; p < top; ++p)
            *p = FW_PATTERN;
        fw_puts("F ");
        fw_hex(f, 2);
        fw_puts("\n");
        for (unsigned r = 0; r < fw_n_rows; ++r) {
            if (load_row(f, r))
                return 1;
            int st = SCT_FN(call)((int)f, in, out);
            fw_hex((unsigned)st, 2);
            for (int j = 0; j < sct_functions[f].out_total; ++j) {
                fw_bits b;
                memcpy(&b, &out[j], sizeof b);
                fw_puts(" ");
                fw_hex(b, 2 * (int)sizeof b);
            }
            fw_puts("\n");
        }
        const volatile uint32_t *p = bottom;
        while (p < top && *p == FW_PATTERN)
            ++p;
        fw_puts("S ");
        fw_hex(f, 2);
        fw_puts(" ");
        fw_hex((unsigned long long)((const char *)stack_pointer() - (const char *)p), 8);
        fw_puts("\n");
        long differ = batch_differences(f);
        if (differ < 0) {
            fw_puts("ERROR the batch entry refused the call\n");
            return 1;
        }
        fw_puts("B ");
        fw_hex(f, 2);
        fw_puts(" ");
        fw_hex((unsigned long long)differ, 8);
        fw_puts("\n");
    }
    fw_puts("E\n");
    return 0;
}

#endif
