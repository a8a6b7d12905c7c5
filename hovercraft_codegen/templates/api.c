${stamp}
#include "${prefix}.h"

#include <math.h>

#include "${prefix}_kernels.h"

typedef ${prefix}_real real;

static int all_finite(const real *values, size_t count) {
    size_t i;
    for (i = 0; i < count; ++i) {
        if (!isfinite(values[i])) {
            return 0;
        }
    }
    return 1;
}

static void pack_measurement(const ${prefix}_measurement *y, real out[4]) {
    out[0] = y->p[0];
    out[1] = y->p[1];
    out[2] = y->psi;
    out[3] = y->omega;
}

static void pack_reference(const ${prefix}_reference *ref, real out[8]) {
    size_t i;
    for (i = 0; i < 2; ++i) {
        out[i] = ref->pd[i];
        out[2 + i] = ref->pd1[i];
        out[4 + i] = ref->pd2[i];
        out[6 + i] = ref->pd3[i];
    }
}

static void pack_observer(const ${prefix}_observer *obs, real out[9]) {
    size_t i;
    for (i = 0; i < 2; ++i) {
        out[i] = obs->p_hat[i];
        out[2 + i] = obs->v_hat[i];
        out[4 + i] = obs->fv_hat[i];
    }
    out[6] = obs->psi_hat;
    out[7] = obs->omega_hat;
    out[8] = obs->fomega_hat;
}

static void unpack_observer(const real in[9], ${prefix}_observer *obs) {
    size_t i;
    for (i = 0; i < 2; ++i) {
        obs->p_hat[i] = in[i];
        obs->v_hat[i] = in[2 + i];
        obs->fv_hat[i] = in[4 + i];
    }
    obs->psi_hat = in[6];
    obs->omega_hat = in[7];
    obs->fomega_hat = in[8];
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
    real y_in[4];
    real state[9] = {${zero}};
    const real *arg[1];
    real *res[1];
    pack_measurement(y, y_in);
    if (!all_finite(y_in, 4)) {
        unpack_observer(state, observer);
        return ${PREFIX}_INVALID_INPUT;
    }
    arg[0] = y_in;
    res[0] = state;
    ${prefix}_kernel_init(arg, res, NULL, NULL, 0);
    unpack_observer(state, observer);
    return ${PREFIX}_OK;
}

${prefix}_status ${prefix}_step(${prefix}_observer *observer, const ${prefix}_measurement *y,
                        const ${prefix}_reference *ref, ${prefix}_command *command) {
    real y_in[4], x_in[9], r_in[8], u[2], applied[2], next[9];
    const real *arg[3];
    real *res[3];
    ${prefix}_status status = ${PREFIX}_OK;
    pack_measurement(y, y_in);
    pack_observer(observer, x_in);
    pack_reference(ref, r_in);
    if (!all_finite(y_in, 4) || !all_finite(x_in, 9) || !all_finite(r_in, 8)) {
        safe_command(command);
        return ${PREFIX}_INVALID_INPUT;
    }
    arg[0] = y_in;
    arg[1] = x_in;
    arg[2] = r_in;
    res[0] = u;
    res[1] = applied;
    res[2] = next;
    ${prefix}_kernel_step(arg, res, NULL, NULL, 0);
    if (!all_finite(u, 2) || !all_finite(next, 9)) {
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
    unpack_observer(next, observer);
    return status;
}

void ${prefix}_control_law(const ${prefix}_measurement *y, const ${prefix}_observer *observer,
                        const ${prefix}_reference *ref, ${prefix}_command *command) {
    real y_in[4], x_in[9], r_in[8], u[2];
    const real *arg[3];
    real *res[1];
    pack_measurement(y, y_in);
    pack_observer(observer, x_in);
    pack_reference(ref, r_in);
    arg[0] = y_in;
    arg[1] = x_in;
    arg[2] = r_in;
    res[0] = u;
    ${prefix}_kernel_control_law(arg, res, NULL, NULL, 0);
    command->thrust = u[0];
    command->torque = u[1];
}

void ${prefix}_reference_at(real t, ${prefix}_reference *ref, real pd4[2]) {
    real out[10];
    const real *arg[1];
    real *res[1];
    size_t i;
    arg[0] = &t;
    res[0] = out;
    ${prefix}_kernel_reference(arg, res, NULL, NULL, 0);
    for (i = 0; i < 2; ++i) {
        ref->pd[i] = out[i];
        ref->pd1[i] = out[2 + i];
        ref->pd2[i] = out[4 + i];
        ref->pd3[i] = out[6 + i];
        if (pd4 != NULL) {
            pd4[i] = out[8 + i];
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
