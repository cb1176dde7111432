"""What ``sc-teleop bench`` measures with: the flag sets of the C builds, input and repeat
counts (full and ``--quick``), the baseline's tolerance and the performance targets."""

from __future__ import annotations

#: (tag, flags, label); "native" is "ours" in the ratios
FLAG_SETS = (("native", "-O2 -march=native", "C -O2 -march=native"), ("generic", "-O2", "C -O2"))
N_INPUTS, N_INPUTS_QUICK = 1024, 64
REPEATS, REPEATS_QUICK = 21, 3
MIN_MS, MIN_MS_QUICK = 20.0, 0.0
PY_CALLS, PY_CALLS_QUICK = 300, 5       # per Python repeat
PY_REPEATS = 5
#: runs of regenerate + compile; the report gives the run of the median total
REGEN_RUNS, REGEN_RUNS_QUICK = 3, 1
#: evaluations per batch call of the Python API (harness.clib)
N_BATCH, N_BATCH_QUICK = 100_000, 10_000
#: Pinocchio + Eigen phidot vs the generated C's, in units of phidot's typical size
CHECK_TOL = 1e-9
#: the performance targets (speed-up over Pinocchio, SX instructions, regenerate + compile)
TARGET_SPEEDUP = 15.0
TARGET_SX = 4000
TARGET_REGEN_S = 20.0
#: the Python API's batch of N_BATCH sc_nullspace (1 thread) against the per-call C, at most
TARGET_BATCH = 0.3
