/* sct_parse: the one reader of text input shared by sct_harness, teleop_loop and the fuzz
 * target (fuzz/fuzz_parser.c).
 *
 * A line is the bytes up to '\n' (or the end of input). A number is what strtod() reads,
 * "nan" and "inf" included; numbers are separated by white space (space, \t, \r, \n, \v, \f).
 * Anything else in a token (a trailing letter, a comma) makes the token "not a number".
 */
#ifndef SCT_PARSE_H
#define SCT_PARSE_H

#include <stddef.h>
#include <stdio.h>

/* What sct_read_line found. */
#define SCT_LINE_OK 0
#define SCT_LINE_EOF 1       /* end of input (or a read error: check ferror) before any byte */
#define SCT_LINE_OVERLONG 2  /* more than max_len bytes; the rest of the line was consumed */
#define SCT_LINE_NUL 3       /* a NUL byte in the line (data, not the end of the string) */

/* Characters of a bad token that a message quotes. */
#define SCT_EXCERPT 24

int sct_is_space(char c);

/* Read one line of at most max_len bytes into buf (max_len + 1 bytes, NUL-terminated,
 * without the '\n'). The whole line is consumed whatever it holds. Returns SCT_LINE_*;
 * an over-long line is reported before a NUL byte. */
int sct_read_line(FILE *in, char *buf, size_t max_len);

/* The white-space-separated numbers of line: the first max are stored in values. Returns
 * how many the line holds (possibly more than max), or -1 with *bad at the first token that
 * is not a number. */
int sct_parse_numbers(const char *line, double *values, int max, const char **bad);

/* Exactly n finite numbers separated by single commas ("0.1,-2,3"), the whole of text.
 * Returns 0, or -1. */
int sct_parse_list(const char *text, double *values, int n);

/* The first SCT_EXCERPT characters of the token at tok, non-printable bytes as '?', for
 * a message; out holds SCT_EXCERPT + 1 bytes. Returns out. */
const char *sct_token_excerpt(const char *tok, char *out);

#endif
