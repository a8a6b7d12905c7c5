${stamp}
/*
 * Observer-based backstepping controller of an underactuated hovercraft,
 * for a fixed-rate loop at ${rate_hz} Hz (${scheme} observer discretisation).
 *
 * Each tick:  status = ${prefix}_step(&observer, &measurement, &reference, &command);
 * then apply `command`. Start with ${prefix}_init(&observer, &first_measurement).
 *
 * All state lives in caller-provided structs: no heap, no mutable globals; any number
 * of vehicles can run in one process, from any number of threads.
 * Units: m, rad, s, N, N m. Frames: p, v, references inertial; psi from inertial x.
 * Build ${prefix}.c with IEEE arithmetic (no -ffast-math / -ffinite-math-only): the
 * rejection of non-finite input relies on NaN and infinities propagating.
 */
#ifndef ${guard}
#define ${guard}

#include <math.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef ${real} ${prefix}_real;

/** Measured each tick: position p (m), heading psi (rad, any branch), yaw rate omega (rad/s). */
typedef struct {
    ${prefix}_real p[2];
    ${prefix}_real psi;
    ${prefix}_real omega;
} ${prefix}_measurement;

/** Reference trajectory p_d and its first three time derivatives. */
typedef struct {
    ${prefix}_real pd[2];
    ${prefix}_real pd1[2];
    ${prefix}_real pd2[2];
    ${prefix}_real pd3[2];
} ${prefix}_reference;

/** Observer state: estimates of p, v, f_v, psi (kept in [-pi, pi)), omega, f_omega. */
typedef struct {
    ${prefix}_real p_hat[2];
    ${prefix}_real v_hat[2];
    ${prefix}_real fv_hat[2];
    ${prefix}_real psi_hat;
    ${prefix}_real omega_hat;
    ${prefix}_real fomega_hat;
} ${prefix}_observer;

/** Command: thrust T (N) along the body x axis, yaw torque tau (N m). */
typedef struct {
    ${prefix}_real thrust;
    ${prefix}_real torque;
} ${prefix}_command;

/** Status of init/step: a combination of these flags (0 is success). */
typedef int ${prefix}_status;
#define ${PREFIX}_OK 0
#define ${PREFIX}_THRUST_SATURATED 1  /* the thrust was clipped to its limits */
#define ${PREFIX}_TORQUE_SATURATED 2  /* the torque was clipped to its limit */
#define ${PREFIX}_INVALID_INPUT 4     /* non-finite input: safe command, state untouched */

#define ${PREFIX}_RATE_HZ ${rate_literal}
#define ${PREFIX}_THRUST_MIN ${thrust_min}
#define ${PREFIX}_THRUST_MAX ${thrust_max}
#define ${PREFIX}_TORQUE_MAX ${torque_max}

/** Observer state from a first measurement: p_hat = p, psi_hat = psi, omega_hat = omega,
 *  zero velocity and disturbance estimates. INVALID_INPUT (state zeroed) if y is not finite. */
${prefix}_status ${prefix}_init(${prefix}_observer *observer, const ${prefix}_measurement *y);

/** One tick: the command from the current estimate and measurement (saturated to the
 *  limits), then the observer update for the next tick with the command actually applied.
 *  On non-finite input: command = {clip(0), 0}, observer untouched, INVALID_INPUT. */
${prefix}_status ${prefix}_step(${prefix}_observer *observer, const ${prefix}_measurement *y,
                        const ${prefix}_reference *ref, ${prefix}_command *command);

/** The continuous-time control law (11), (14) alone, unsaturated. */
void ${prefix}_control_law(const ${prefix}_measurement *y, const ${prefix}_observer *observer,
                        const ${prefix}_reference *ref, ${prefix}_command *command);

/** The design's reference at time t (s); pd4, if not NULL, receives p_d''''. */
void ${prefix}_reference_at(${prefix}_real t, ${prefix}_reference *ref, ${prefix}_real pd4[2]);

/** The same over arrays of n independent vehicles (status may be NULL). */
void ${prefix}_step_batch(size_t n, ${prefix}_observer *observer, const ${prefix}_measurement *y,
                        const ${prefix}_reference *ref, ${prefix}_command *command,
                        ${prefix}_status *status);
void ${prefix}_control_law_batch(size_t n, const ${prefix}_measurement *y,
                        const ${prefix}_observer *observer, const ${prefix}_reference *ref,
                        ${prefix}_command *command);
void ${prefix}_reference_batch(size_t n, const ${prefix}_real *t, ${prefix}_reference *ref,
                        ${prefix}_real (*pd4)[2]);

#ifdef __cplusplus
}
#endif

#endif /* ${guard} */
