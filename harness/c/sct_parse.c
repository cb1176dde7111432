/* sct_parse: line and number reading for the harness programs (see sct_parse.h). */
#include "sct_parse.h"

#include <math.h>
#include <stdlib.h>

int sct_is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

int sct_read_line(FILE *in, char *buf, size_t max_len)
{
    int c, has_nul = 0, overlong = 0;
    size_t len = 0;
    /* by getc: a NUL byte is data (rejected), not the end of the string */
    while ((c = getc(in)) != EOF && c != '\n') {
        if (c == '\0') {
            has_nul = 1;
        }
        if (len < max_len) {
            buf[len] = (char)c;
        } else {
            overlong = 1;
        }
        ++len;
    }
    buf[len < max_len ? len : max_len] = '\0';
    if (c == EOF && len == 0) {
        return SCT_LINE_EOF;
    }
    return overlong ? SCT_LINE_OVERLONG : has_nul ? SCT_LINE_NUL : SCT_LINE_OK;
}

int sct_parse_numbers(const char *line, double *values, int max, const char **bad)
{
    int count = 0;
    const char *p = line;
    for (;;) {
        char *end;
        double x;
        while (*p != '\0' && sct_is_space(*p)) {
            ++p;
        }
        if (*p == '\0') {
            return count;
        }
        x = strtod(p, &end);
        if (end == p || (*end != '\0' && !sct_is_space(*end))) {
            *bad = p;
            return -1;
        }
        if (count < max) {
            values[count] = x;
        }
        ++count;
        p = end;
    }
}

int sct_parse_list(const char *text, double *values, int n)
{
    const char *p = text;
    int k;
    for (k = 0; k < n; ++k) {
        char *end;
        values[k] = strtod(p, &end);
        if (end == p || !isfinite(values[k])) {
            return -1;
        }
        p = end;
        if (k < n - 1) {
            if (*p != ',') {
                return -1;
            }
            ++p;
        }
    }
    return *p == '\0' ? 0 : -1;
}

const char *sct_token_excerpt(const char *tok, char *out)
{
    int k;
    for (k = 0; k < SCT_EXCERPT && tok[k] != '\0' && !sct_is_space(tok[k]); ++k) {
        char c = tok[k];
        out[k] = (c >= 32 && c < 127) ? c : '?';
    }
    out[k] = '\0';
    return out;
}
