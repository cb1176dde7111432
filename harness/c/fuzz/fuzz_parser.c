/* libFuzzer target for the sct_harness input parser (optional, not in CI; `sc-teleop robustness --libfuzzer`).
 *
 * The harness's own main() is compiled in unchanged (renamed) and fed the fuzz input as its
 * stdin; the first byte picks the function (kinematics, 11 inputs, or sc_nullspace, 19) and
 * the precision. stdout goes to /dev/null. Build and run (clang with libFuzzer):
 *
 *   harness/fuzz/run_libfuzzer.sh [SECONDS]
 */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>

#define main sct_harness_main
#include "../sct_harness.c"
#undef main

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
