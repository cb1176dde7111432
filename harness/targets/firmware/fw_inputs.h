/* The input rows the firmware evaluates, written per build by harness/targets/firmware.py
 * (fw_inputs.c in the build cache): for function i of sct_functions, fw_n_rows rows of
 * fw_in_total[i] scalars, stored as the IEEE bits of the precision's type. */
#ifndef FW_INPUTS_H
#define FW_INPUTS_H

#include <stdint.h>

#if defined(SCT_FLOAT)
typedef uint32_t fw_bits;
#else
typedef uint64_t fw_bits;
#endif

extern const unsigned fw_n_functions;
extern const unsigned fw_n_rows;
extern const unsigned fw_in_total[];
extern const fw_bits *const fw_inputs[];

#endif
