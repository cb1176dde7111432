/* sct_harness --batch: the rows through the batch entry (sct_batch_rows.h). */
#include <stdlib.h>

#include "sc_teleop.h"
#include "sct_batch_rows.h"

int sct_rows_add(sct_rows *rows, const double *row, int width)
{
    long k;
    if (rows->n == rows->capacity) {
        long cap = rows->capacity ? 2 * rows->capacity : 256;
        double *grown = (double *)realloc(rows->values, (size_t)cap * (size_t)width * sizeof(double));
        if (grown == NULL) {
            return -1;
        }
        rows->values = grown;
        rows->capacity = cap;
    }
    rows->width = width;
    for (k = 0; k < width; ++k) {
        rows->values[rows->n * width + k] = row[k];
    }
    ++rows->n;
    return 0;
}

void sct_rows_free(sct_rows *rows)
{
    free(rows->values);
    rows->values = NULL;
    rows->n = rows->capacity = 0;
}

/* SCT_ROWS_BATCH(p, real, fmt): the body of one precision. The caller's layout of the
 * batch entry: input k as n rows of its size, output k likewise. */
#define SCT_ROWS_BATCH(p, real, fmt)                                                                  \
    static int batch_##p(const sct_rows *rows, const sct_function_info *fi, int index, FILE *out)   \
    {                                                                                               \
        long n = rows->n, i, work_size = sct_##p##_batch_work(index);                             \
        real *in = (real *)malloc(((size_t)n * (size_t)fi->in_total + 1) * sizeof(real));         \
        real *res = (real *)malloc(((size_t)n * (size_t)fi->out_total + 1) * sizeof(real));       \
        real *work = (real *)malloc((size_t)(work_size > 0 ? work_size : 1) * sizeof(real));      \
        int *status = (int *)malloc(((size_t)n + 1) * sizeof(int));                                \
        const real *in_ptr[64];                                                                     \
        real *out_ptr[64];                                                                          \
        int k, st = -1;                                                                             \
        long off, j;                                                                                \
        if (in && res && work && status && fi->n_in <= 64 && fi->n_out <= 64) {                     \
            for (k = 0, off = 0; k < fi->n_in; off += n * fi->in_sizes[k], ++k) {                   \
                int col = 0, c;                                                                     \
                for (c = 0; c < k; ++c) {                                                           \
                    col += fi->in_sizes[c];                                                         \
                }                                                                                   \
                for (i = 0; i < n; ++i) {                                                           \
                    for (j = 0; j < fi->in_sizes[k]; ++j) {                                         \
                        in[off + i * fi->in_sizes[k] + j] = (real)rows->values[i * rows->width + col + j]; \
                    }                                                                               \
                }                                                                                   \
                in_ptr[k] = in + off;                                                               \
            }                                                                                       \
            for (k = 0, off = 0; k < fi->n_out; off += n * fi->out_rows[k] * fi->out_cols[k], ++k) { \
                out_ptr[k] = res + off;                                                             \
            }                                                                                       \
            st = sct_##p##_call_batch(index, n, in_ptr, out_ptr, status, work, work_size);          \
        }                                                                                           \
        for (i = 0; st == SCT_OK && i < n; ++i) {                                                   \
            for (k = 0; k < fi->n_out; ++k) {                                                       \
                long size = fi->out_rows[k] * fi->out_cols[k];                                      \
                for (j = 0; j < size; ++j) {                                                        \
                    fprintf(out, fmt " ", (double)out_ptr[k][i * size + j]);                        \
                }                                                                                   \
            }                                                                                       \
            fprintf(out, "%d\n", status[i]);                                                        \
        }                                                                                           \
        free(in);                                                                                   \
        free(res);                                                                                  \
        free(work);                                                                                 \
        free(status);                                                                               \
        return st;                                                                                  \
    }

SCT_ROWS_BATCH(d, double, "%.17g")
SCT_ROWS_BATCH(f, float, "%.9g")

int sct_rows_print_batch(const sct_rows *rows, int index, int use_float, FILE *out)
{
    const sct_function_info *fi = &sct_functions[index];
    return use_float ? batch_f(rows, fi, index, out) : batch_d(rows, fi, index, out);
}
