/* sct_harness: evaluate the generated functions on input rows.
 *
 *   sct_harness --list
 *       one line per function: name, inputs (name[size]) and outputs (name[rows x cols])
 *   sct_harness [--precision double|float] [--batch] FUNCTION  < rows
 *       one evaluation per input line: whitespace-separated numbers, the function's
 *       inputs concatenated in declared order (quat w x y z, phi 1..n, S 1..6, ell,
 *       param). One output line per input line: the outputs concatenated (matrices
 *       row-major) with round-trip precision (%.17g double, %.9g float), then the status.
 *       --batch: all rows in one call of the batch entry (sct_<p>_call_batch), printed
 *       the same way after the last line; the same text as without it (the batch entries
 *       are bit for bit the per-call functions).
 *
 * A malformed line (too few or too many numbers, a token that is not a number, a line
 * longer than SCT_MAX_LINE) gives a message naming its line number on stderr and no
 * output line; the remaining lines are still evaluated and the exit status is 2.
 * "nan" and "inf" are numbers: they reach the API, which answers SCT_E_NONFINITE.
 * Lines and numbers are read by sct_parse (shared with teleop_loop and the fuzz target).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sc_teleop.h"
#include "sct_parse.h"
#include "sct_batch_rows.h"

#define SCT_MAX_LINE 65536
#define SCT_MAX_VALUES 1024

static void usage(FILE *f)
{
    fprintf(f, "usage: sct_harness --list\n"
               "       sct_harness [--precision double|float] FUNCTION < rows\n");
}

static void list_functions(void)
{
    int i, k;
    for (i = 0; i < SCT_N_FUNCTIONS; ++i) {
        const sct_function_info *fi = &sct_functions[i];
        printf("%s  in:", fi->name);
        for (k = 0; k < fi->n_in; ++k) {
            printf(" %s[%d]", fi->in_names[k], fi->in_sizes[k]);
        }
        printf("  out:");
        for (k = 0; k < fi->n_out; ++k) {
            printf(" %s[%dx%d]", fi->out_names[k], fi->out_rows[k], fi->out_cols[k]);
        }
        printf("\n");
    }
}

static int find_function(const char *name)
{
    int i;
    for (i = 0; i < SCT_N_FUNCTIONS; ++i) {
        if (strcmp(sct_functions[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

int main(int argc, char **argv)
{
    static char line[SCT_MAX_LINE + 1];
    static double values[SCT_MAX_VALUES];
    static double out_d[SCT_MAX_VALUES];
    static float in_f[SCT_MAX_VALUES];
    static float out_f[SCT_MAX_VALUES];
    const char *precision = "double";
    const char *fname = NULL;
    const sct_function_info *fi;
    int index, a, use_float, batch = 0, errors = 0;
    sct_rows rows = {0, 0, 0, 0};
    long lineno = 0;

    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--list") == 0) {
            list_functions();
            return 0;
        } else if (strcmp(argv[a], "--help") == 0 || strcmp(argv[a], "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[a], "--batch") == 0) {
            batch = 1;
        } else if (strcmp(argv[a], "--precision") == 0 && a + 1 < argc) {
            precision = argv[++a];
        } else if (argv[a][0] == '-') {
            fprintf(stderr, "sct_harness: unknown option '%s'\n", argv[a]);
            usage(stderr);
            return 2;
        } else if (fname == NULL) {
            fname = argv[a];
        } else {
            fprintf(stderr, "sct_harness: more than one function named\n");
            return 2;
        }
    }
    if (strcmp(precision, "double") != 0 && strcmp(precision, "float") != 0) {
        fprintf(stderr, "sct_harness: --precision must be double or float, not '%s'\n", precision);
        return 2;
    }
    if (fname == NULL) {
        usage(stderr);
        return 2;
    }
    index = find_function(fname);
    if (index < 0) {
        fprintf(stderr, "sct_harness: unknown function '%s' (see --list)\n", fname);
        return 2;
    }
    fi = &sct_functions[index];
    use_float = strcmp(precision, "float") == 0;

    for (;;) {
        int status, count, k;
        const char *bad = NULL;
        char excerpt[SCT_EXCERPT + 1];
        int got = sct_read_line(stdin, line, SCT_MAX_LINE);
        if (got == SCT_LINE_EOF) {
            break;
        }
        ++lineno;
        if (got == SCT_LINE_OVERLONG) {
            fprintf(stderr, "sct_harness: line %ld: longer than %d characters\n", lineno, SCT_MAX_LINE);
            ++errors;
            continue;
        }
        if (got == SCT_LINE_NUL) {
            fprintf(stderr, "sct_harness: line %ld: contains a NUL byte\n", lineno);
            ++errors;
            continue;
        }
        count = sct_parse_numbers(line, values, SCT_MAX_VALUES, &bad);
        if (count < 0) {
            fprintf(stderr, "sct_harness: line %ld: not a number: '%s'\n", lineno, sct_token_excerpt(bad, excerpt));
            ++errors;
            continue;
        }
        if (count != fi->in_total) {
            fprintf(stderr, "sct_harness: line %ld: expected %d numbers for %s, got %d\n", lineno,
                    fi->in_total, fi->name, count);
            ++errors;
            continue;
        }
        if (batch) {
            if (sct_rows_add(&rows, values, count) != 0) {
                fprintf(stderr, "sct_harness: out of memory at line %ld\n", lineno);
                return 2;
            }
            continue;
        }
        if (use_float) {
            for (k = 0; k < count; ++k) {
                in_f[k] = (float)values[k];
            }
            status = sct_f_call(index, in_f, out_f);
            for (k = 0; k < fi->out_total; ++k) {
                printf("%.9g ", (double)out_f[k]);
            }
        } else {
            status = sct_d_call(index, values, out_d);
            for (k = 0; k < fi->out_total; ++k) {
                printf("%.17g ", out_d[k]);
            }
        }
        printf("%d\n", status);
    }
    if (ferror(stdin)) {
        fprintf(stderr, "sct_harness: read error after line %ld\n", lineno);
        return 2;
    }
    if (batch) {
        int st = sct_rows_print_batch(&rows, index, use_float, stdout);
        sct_rows_free(&rows);
        if (st != SCT_OK) {
            fprintf(stderr, "sct_harness: the batch entry of %s answered %d (%s)\n", fi->name, st,
                    sct_status_string(st));
            return 2;
        }
    }
    return errors ? 2 : 0;
}
