/* sct_loop: one control period of the operator loop over the generated laws.
 *
 * The one definition of the step that teleop_loop and the operator console (the same C
 * compiled to WebAssembly) both run. A step holds the command (S, l) over the period dt,
 * evaluates the law and integrates the zero-momentum state, base attitude quat [w, x, y, z]
 * (base -> inertial) and joint angles phi, by RK4 (or explicit Euler):
 *
 *       phidot, w0 = law(quat, phi, S, l, param)
 *       d(quat)/dt = 1/2 [0; w0] (x) quat       (w0 in the inertial frame)
 *       d(phi)/dt  = phidot
 *
 * Limits (the model's sct_phidot_max, sct_phi_min, sct_phi_max, or the caller's):
 * - rate: every law evaluation's phidot (and with it w0, linear in phidot) is scaled by
 *   s = min(1, min_k phidot_max_k / |phidot_k|), one factor for all joints, so J phidot keeps
 *   the commanded direction and the end effector stays on its line, slower. The quotient is
 *   formed only where |phidot_k| > phidot_max_k > 0: no division by a vanishing quantity.
 *   The step is then SCT_LOOP_RATE_LIMITED. Where the law asks for more than
 *   1/SCT_LOOP_MIN_SCALE times the limits (s < SCT_LOOP_MIN_SCALE: a non-SC law at a
 *   singularity, its rates growing without bound) the end effector would crawl at less than
 *   SCT_LOOP_MIN_SCALE of the commanded speed along a singular direction: the step is not
 *   taken, SCT_LOOP_STALLED, joint rates zero.
 * - angle: a step whose end state would take a joint outside [phi_min_k, phi_max_k] (or
 *   further outside, if it starts there) is not taken: SCT_LOOP_JOINT_LIMIT, state unchanged,
 *   joint rates zero.
 * A law status other than SCT_OK (SCT_E_SINGULAR of a non-SC law at a singularity, bad
 * input) is SCT_LOOP_SAFE_STOP: state unchanged, joint rates zero.
 *
 * Plain C99, no allocation, no I/O, no libc beyond sqrt and fabs: it builds for every
 * target the generated code builds for.
 */
#ifndef SCT_LOOP_H
#define SCT_LOOP_H

#include <stddef.h>

#include "sc_teleop.h"

/* Step states: the result of sct_loop_step (names: sct_loop_state_name) */
#define SCT_LOOP_OK 0            /* stepped; no limit active */
#define SCT_LOOP_RATE_LIMITED 1  /* stepped with phidot scaled uniformly to the rate limits */
#define SCT_LOOP_JOINT_LIMIT 2   /* not stepped: a joint would leave its angle range; joint rates zero */
#define SCT_LOOP_SAFE_STOP 3     /* not stepped: the law's status is not SCT_OK; joint rates zero */
#define SCT_LOOP_STALLED 4       /* not stepped: the rate limits would scale phidot below SCT_LOOP_MIN_SCALE; joint rates zero */
#define SCT_LOOP_N_STATES 5

/* The smallest rate-limit factor s a step is taken with (SCT_LOOP_STALLED below it) */
#define SCT_LOOP_MIN_SCALE 1e-3

typedef struct {
    double quat[4];        /* base attitude, unit quaternion [w, x, y, z], base -> inertial */
    double phi[SCT_N];     /* joint angles [rad] */
} sct_loop_state;

typedef struct {
    int law;               /* index of the law in sct_functions (sct_loop_find_law) */
    int use_float;         /* evaluate the law in float (sct_f_*); the state stays double */
    int rk4;               /* 1: classical RK4 (4 law evaluations), 0: explicit Euler */
    double dt;             /* control period [s], > 0 */
    double S[6];           /* unit command screw [v; w], inertial frame (S = 0 holds still) */
    double ell;            /* command magnitude l (xdot = l S) */
    double param;          /* eps of sc_nullspace, lambda of dls, unused otherwise */
    const double *phidot_max;  /* SCT_N rate limits [rad/s], or NULL: none */
    const double *phi_min;     /* SCT_N lower angle limits [rad], or NULL: none */
    const double *phi_max;     /* SCT_N upper angle limits [rad], or NULL: none */
} sct_loop_config;

typedef struct {
    double phidot[SCT_N];  /* joint rates at the start of the step, after scaling; zero if not stepped */
    double w0[3];          /* base angular velocity at the start of the step, inertial frame [rad/s] */
    double scale;          /* smallest rate-limit factor s of the step's evaluations (1: none) */
    int law_status;        /* the law's first status other than SCT_OK, or SCT_OK */
    int joint;             /* SCT_LOOP_JOINT_LIMIT: the first joint (0-based) that would leave its range; else -1 */
} sct_loop_result;

/* One control period from *x (updated when the result is SCT_LOOP_OK or
 * SCT_LOOP_RATE_LIMITED). Bad input is a safe stop (SCT_LOOP_SAFE_STOP, zero rates) with
 * law_status naming it: no law of that index (SCT_E_INDEX); a dt that is not positive and
 * finite, a rate limit that is not positive, an angle range that is NaN or empty
 * (SCT_E_PARAM); a quaternion that is not finite (SCT_E_NONFINITE) or not unit within
 * SCT_QUAT_TOL (SCT_E_QUAT). NULL limit pointers are the only way to say "no limit". */
int sct_loop_step(const sct_loop_config *c, sct_loop_state *x, sct_loop_result *r);

/* "OK", "RATE_LIMITED", "JOINT_LIMIT", "SAFE_STOP", "STALLED"; "UNKNOWN" for any other value. */
const char *sct_loop_state_name(int state);

/* The index of the law called name (a function quat, phi, S, ell, param -> phidot, w0), or -1. */
int sct_loop_find_law(const char *name);

#endif
