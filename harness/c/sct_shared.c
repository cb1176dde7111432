/* libsct_shared: the generated library as a shared object for ctypes. Every public
 * sct_* function of sc_teleop.h is exported; this file adds a way to check that the
 * loaded object was generated from the expected model. */
#include "sc_teleop.h"

const char *sct_shared_model_sha256(void)
{
    return SCT_MODEL_SHA256;
}

int sct_shared_n_joints(void)
{
    return SCT_N;
}
