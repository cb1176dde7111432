/* libsct_shared: the generated library as a shared object for ctypes (harness/clib.py,
 * the Python API). Every public sct_* function of sc_teleop.h is exported, the function
 * table sct_functions included; this file adds the model check and a batch entry, so
 * that N evaluations cost one foreign call. */
#include "sc_teleop.h"

const char *sct_shared_model_sha256(void)
{
    return SCT_MODEL_SHA256;
}

const char *sct_shared_model_name(void)
{
    return SCT_MODEL_NAME;
}

int sct_shared_n_joints(void)
{
    return SCT_N;
}

int sct_shared_n_functions(void)
{
    return SCT_N_FUNCTIONS;
}

/* n evaluations of function `index` (table order): row i of `in` (in_total scalars) gives
 * row i of `out` (out_total scalars) and status[i]. Returns SCT_E_INDEX (nothing written)
 * for an unknown index, else SCT_OK; the evaluations' statuses are in status[].
 * SCT_SHARED_BATCH(p, real) defines sct_shared_batch_<p> over sct_<p>_call: one body for
 * both precisions. */
#define SCT_SHARED_BATCH(p, real)                                                          \
    int sct_shared_batch_##p(int index, long n, const real *in, real *out, int *status)   \
    {                                                                                      \
        long i, n_in, n_out;                                                               \
        if (index < 0 || index >= SCT_N_FUNCTIONS) {                                       \
            return SCT_E_INDEX;                                                            \
        }                                                                                  \
        n_in = sct_functions[index].in_total;                                              \
        n_out = sct_functions[index].out_total;                                            \
        for (i = 0; i < n; ++i) {                                                          \
            status[i] = sct_##p##_call(index, in + i * n_in, out + i * n_out);             \
        }                                                                                  \
        return SCT_OK;                                                                     \
    }

SCT_SHARED_BATCH(d, double)
SCT_SHARED_BATCH(f, float)
