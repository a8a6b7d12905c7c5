${stamp}
#include "${prefix}.h"

#include <math.h>
#include <string.h>

/* ---- kernels: CasADi's code generator, from the symbolic derivation ---- */
${kernels}
/* ---- API ---- */

typedef ${prefix}_real real;

static int measurement_finite(const ${prefix}_measurement *y) {
    return ${measurement_finite};
}

static int observer_finite(const ${prefix}_observer *observer) {
    return ${observer_finite};
}

static void safe_command(${prefix}_command *command) {
    real thrust = ${zero};
    if (thrust < ${PREFIX}_THRUST_MIN) {
        thrust = ${PREFIX}_THRUST_MIN;
    }
    if (thrust > ${PREFIX}_THRUST_MAX) {
        thrust = ${PREFIX}_THRUST_MAX;
    }
    command->thrust = thrust;
    command->torque = ${zero};
}

${prefix}_status ${prefix}_init(${prefix}_observer *observer, const ${prefix}_measurement *y) {
    if (!measurement_finite(y)) {
        memset(observer, 0, sizeof *observer);
        return ${PREFIX}_INVALID_INPUT;
    }
${init_call}
    return ${PREFIX}_OK;
}

${prefix}_status ${prefix}_step(${prefix}_observer *observer, const ${prefix}_measurement *y,
                        const ${prefix}_reference *ref, ${prefix}_command *command) {
    real u[2], applied[2];
    ${prefix}_observer next_estimate, *next = &next_estimate;
    ${prefix}_status status = ${PREFIX}_OK;
${step_input_check}${step_call}
    /* Any input not tested above reaches u or next through operations that carry NaN and
     * infinities (shown at generation), so a non-finite input is caught here, before the
     * state is written. */
    if (!(isfinite(u[0]) && isfinite(u[1]) && observer_finite(next))) {
        safe_command(command);
        return ${PREFIX}_INVALID_INPUT;
    }
    if (applied[0] != u[0]) {
        status |= ${PREFIX}_THRUST_SATURATED;
    }
    if (applied[1] != u[1]) {
        status |= ${PREFIX}_TORQUE_SATURATED;
    }
    command->thrust = applied[0];
    command->torque = applied[1];
    *observer = next_estimate;
    return status;
}

void ${prefix}_control_law(const ${prefix}_measurement *y, const ${prefix}_observer *observer,
                        const ${prefix}_reference *ref, ${prefix}_command *command) {
    real u[2];
${control_law_call}
    command->thrust = u[0];
    command->torque = u[1];
}

void ${prefix}_reference_at(real t, ${prefix}_reference *ref, real pd4[2]) {
    real derivatives[10];
    size_t i;
${reference_call}
    for (i = 0; i < 2; ++i) {
        ref->pd[i] = derivatives[i];
        ref->pd1[i] = derivatives[2 + i];
        ref->pd2[i] = derivatives[4 + i];
        ref->pd3[i] = derivatives[6 + i];
        if (pd4 != NULL) {
            pd4[i] = derivatives[8 + i];
        }
    }
}

void ${prefix}_step_batch(size_t n, ${prefix}_observer *observer, const ${prefix}_measurement *y,
                        const ${prefix}_reference *ref, ${prefix}_command *command,
                        ${prefix}_status *status) {
    size_t i;
    for (i = 0; i < n; ++i) {
        ${prefix}_status s = ${prefix}_step(&observer[i], &y[i], &ref[i], &command[i]);
        if (status != NULL) {
            status[i] = s;
        }
    }
}

void ${prefix}_control_law_batch(size_t n, const ${prefix}_measurement *y,
                        const ${prefix}_observer *observer, const ${prefix}_reference *ref,
                        ${prefix}_command *command) {
    size_t i;
    for (i = 0; i < n; ++i) {
        ${prefix}_control_law(&y[i], &observer[i], &ref[i], &command[i]);
    }
}

void ${prefix}_reference_batch(size_t n, const real *t, ${prefix}_reference *ref, real (*pd4)[2]) {
    size_t i;
    for (i = 0; i < n; ++i) {
        ${prefix}_reference_at(t[i], &ref[i], pd4 != NULL ? pd4[i] : NULL);
    }
}
