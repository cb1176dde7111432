/* libFuzzer target for sct_parse, the line and number reader of sct_harness and teleop_loop
 * (optional, not in CI).
 *
 * Each input goes twice through the parser: line by line through sct_read_line and
 * sct_parse_numbers directly, with their contracts checked (a bad token lies inside its
 * line, a count never goes negative otherwise, an excerpt is short and printable), and
 * through the harness's own main() (compiled in, renamed) as its stdin, so that parsed rows
 * reach the generated API. The first byte picks the function (kinematics, sc_nullspace, dls,
 * closed_forms) and the precision. stdout goes to /dev/null. Build and run (clang with
 * libFuzzer):
 *
 *   harness/c/fuzz/run_libfuzzer.sh [SECONDS]
 */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define main sct_harness_main
#include "../sct_harness.c"
#undef main

#define FUZZ_MAX_LINE 4096

static void check_parser(const uint8_t *data, size_t size)
{
    static char buf[FUZZ_MAX_LINE + 1];
    static double values[64];
    FILE *in = fmemopen((void *)data, size, "r");
    int got;
    if (in == NULL) {
        return;
    }
    while ((got = sct_read_line(in, buf, FUZZ_MAX_LINE)) != SCT_LINE_EOF) {
        const char *bad = NULL;
        char excerpt[SCT_EXCERPT + 1];
        int count, k;
        if (got != SCT_LINE_OK) {
            continue;
        }
        count = sct_parse_numbers(buf, values, 64, &bad);
        if (count < 0) {
            if (bad == NULL || bad < buf || bad >= buf + strlen(buf) || sct_is_space(*bad)) {
                abort();
            }
            sct_token_excerpt(bad, excerpt);
            if (strlen(excerpt) > SCT_EXCERPT) {
                abort();
            }
            for (k = 0; excerpt[k] != '\0'; ++k) {
                if (excerpt[k] < 32 || excerpt[k] >= 127) {
                    abort();
                }
            }
        }
    }
    fclose(in);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static int init = 0;
    static const char *fns[] = {"kinematics", "sc_nullspace", "dls", "closed_forms"};
    char *argv[5];
    FILE *in, *saved = stdin;
    if (!init) {
        if (freopen("/dev/null", "w", stdout) == NULL) {
            return 0;
        }
        init = 1;
    }
    if (size < 2) {
        return 0;
    }
    check_parser(data + 1, size - 1);
    in = fmemopen((void *)(data + 1), size - 1, "r");
    if (in == NULL) {
        return 0;
    }
    argv[0] = (char *)"sct_harness";
    argv[1] = (char *)"--precision";
    argv[2] = (char *)((data[0] & 1) ? "float" : "double");
    argv[3] = (char *)fns[(data[0] >> 1) & 3];
    argv[4] = NULL;
    stdin = in;
    (void)sct_harness_main(4, argv);
    stdin = saved;
    fclose(in);
    return 0;
}
