/* Rows of one function's concatenated inputs, evaluated by the batch entry
 * (sct_<p>_call_batch) and printed as sct_harness prints a per-call evaluation. */
#ifndef SCT_BATCH_ROWS_H
#define SCT_BATCH_ROWS_H

#include <stdio.h>

typedef struct {
    double *values;      /* n rows of width numbers */
    long n;
    long capacity;       /* rows */
    int width;
} sct_rows;

/* Append one row of `width` numbers (the first row sets the width); 0, or -1 without memory. */
int sct_rows_add(sct_rows *rows, const double *row, int width);

/* Evaluate every row of function `index` with sct_d_call_batch (sct_f_call_batch: the rows
 * rounded to float) and print one line per row: the outputs (%.17g, %.9g), the status. Returns
 * the batch entry's answer (SCT_OK, or nothing printed). */
int sct_rows_print_batch(const sct_rows *rows, int index, int use_float, FILE *out);

void sct_rows_free(sct_rows *rows);

#endif
