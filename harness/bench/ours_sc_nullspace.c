/* The generated sct_d_sc_nullspace as pin_baseline.cpp times it, in its own translation
 * unit so that the (slow to compile) Pinocchio program does not depend on the generated
 * header. */
#include "sc_teleop.h"

void sctb_ours_sc_nullspace(const double *x, double *phidot);

void sctb_ours_sc_nullspace(const double *x, double *phidot)
{
    double w0[3];
    (void)sct_d_sc_nullspace(x, x + 4, x + 4 + SCT_N, x[10 + SCT_N], x[11 + SCT_N], phidot, w0);
}
