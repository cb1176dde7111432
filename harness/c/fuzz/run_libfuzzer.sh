#!/bin/sh
# Build the libFuzzer target for sct_parse (the harness's line and number reader) with ASan + UBSan and run it for
# SECONDS (default 60) from a seed corpus in $OUT/corpus/ (written if missing).
# Needs clang with -fsanitize=fuzzer (Debian: apt-get install clang). Not part of CI.
set -e
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
GEN=${GEN:-$ROOT/generated}
OUT=${OUT:-${SC_TELEOP_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sc-teleop}/libfuzzer}
SECONDS_=${1:-60}
mkdir -p "$OUT/corpus"
clang -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
    -I "$GEN" -I "$ROOT/harness/c" "$ROOT/harness/c/fuzz/fuzz_parser.c" "$ROOT/harness/c/sct_parse.c" \
    "$GEN"/sct_[df]_*.c "$GEN/sct_info.c" \
    -lm -o "$OUT/fuzz_parser"
printf '\0001 0 0 0 0 0 0 0 0 0 0\n' > "$OUT/corpus/kin"
printf '\0021 0 0 0 0 -1.5 0 1.5 0 1.5 0 -0.7 0 -0.7 0 0 0 3 0.01\n' > "$OUT/corpus/scn"
cd "$OUT" && ./fuzz_parser -max_total_time="$SECONDS_" -max_len=200000 -print_final_stats=1 -close_fd_mask=3 corpus
