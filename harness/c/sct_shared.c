/* libsct_shared: the generated library as a shared object for ctypes (harness/clib.py,
 * the Python API). Every public sct_* function of sc_teleop.h is exported, the function
 * table sct_functions and the batch entries included (N evaluations are one foreign call of
 * sct_<p>_call_batch); this file adds the model check and the batch block size. */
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

/* Configurations per block of the batch entries (sct_<p>_call_batch): the Python API's
 * threads split a batch at multiples of it. */
int sct_shared_batch_lanes_d(void)
{
    return SCT_D_BATCH_LANES;
}

int sct_shared_batch_lanes_f(void)
{
    return SCT_F_BATCH_LANES;
}
