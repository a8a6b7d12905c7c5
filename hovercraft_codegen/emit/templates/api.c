{% import "macros.jinja" as macros %}
{{ stamp }}
#include "{{ prefix }}.h"

#include <math.h>
#include <string.h>

/* ---- kernels: CasADi's code generator, from the symbolic derivation ---- */
{{ kernels }}
/* ---- API ---- */

typedef {{ prefix }}_real real;

static int measurement_finite(const {{ prefix }}_measurement *y) {
    return {{ macros.finite_test(lvalues("y", layout.measurement)) }};
}

static int observer_finite(const {{ prefix }}_observer *observer) {
    return {{ macros.finite_test(lvalues("observer", layout.observer)) }};
}

static void safe_command({{ prefix }}_command *command) {
    real thrust = {{ macros.literal(0, single) }};
    if (thrust < {{ PREFIX }}_THRUST_MIN) {
        thrust = {{ PREFIX }}_THRUST_MIN;
    }
    if (thrust > {{ PREFIX }}_THRUST_MAX) {
        thrust = {{ PREFIX }}_THRUST_MAX;
    }
    command->thrust = thrust;
    command->torque = {{ macros.literal(0, single) }};
}

{{ prefix }}_status {{ prefix }}_init({{ prefix }}_observer *observer, const {{ prefix }}_measurement *y) {
    if (y == NULL || !measurement_finite(y)) {
        memset(observer, 0, sizeof *observer);
        return {{ PREFIX }}_INVALID_INPUT;
    }
{{ macros.kernel_call(prefix, calls.init) }}    observer->missed = {{ macros.literal(0, single) }};
    return {{ PREFIX }}_OK;
}

/* The gate: a measured position farther than INNOVATION_GATE from the estimate is refused,
 * unless MAX_COAST ticks have gone without a measurement (then any is accepted, so that
 * a real jump, which the gate refuses, is taken after MAX_COAST ticks of coasting). */
static int refused(const {{ prefix }}_observer *observer, const {{ prefix }}_measurement *y) {
    const real dx = y->p[0] - observer->p_hat[0], dy = y->p[1] - observer->p_hat[1];
    return {{ PREFIX }}_INNOVATION_GATE > 0 && observer->missed < {{ PREFIX }}_MAX_COAST &&
           dx * dx + dy * dy > {{ PREFIX }}_INNOVATION_GATE * {{ PREFIX }}_INNOVATION_GATE;
}

{{ prefix }}_status {{ prefix }}_step({{ prefix }}_observer *observer, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command) {
    real u[{{ layout.command.size }}], applied[{{ layout.command.size }}];
    {{ prefix }}_observer next_estimate, *next = &next_estimate;
    {{ prefix }}_status status = {{ PREFIX }}_OK;
    int measured = y != NULL && measurement_finite(y);
{% if unchecked %}
    if (!({{ macros.finite_test(unchecked) }})) {
        safe_command(command);
        return {{ PREFIX }}_INVALID_INPUT;
    }
{% endif %}
    if (measured && refused(observer, y)) {
        measured = 0;
        status |= {{ PREFIX }}_GATED;
    }
    if (measured) {
{{ macros.kernel_call(prefix, calls.step)|indent(4, true) }}        next->missed = {{ macros.literal(0, single) }};
    } else if (observer->missed < {{ PREFIX }}_MAX_COAST) {
{{ macros.kernel_call(prefix, calls.coast)|indent(4, true) }}        next->missed = observer->missed + {{ macros.literal(1, single) }};
        status |= {{ PREFIX }}_COASTING;
    } else {
        safe_command(command);
        return status | {{ PREFIX }}_SAFE;
    }
    /* Any input not tested above reaches u or next through operations that carry NaN and
     * infinities (shown at generation), so a non-finite input is caught here, before the
     * state is written. */
    if (!(isfinite(u[0]) && isfinite(u[1]) && observer_finite(next))) {
        safe_command(command);
        return {{ PREFIX }}_INVALID_INPUT;
    }
{% for flag in layout.saturation_flags %}
{% set i = layout.command.offset(flag.saturates) %}
    if (applied[{{ i }}] != u[{{ i }}]) {
        status |= {{ PREFIX }}_{{ flag.name }};
    }
{% endfor %}
{% for f in layout.command.fields %}
    command->{{ f.name }} = applied[{{ layout.command.offset(f.name) }}];
{% endfor %}
    *observer = next_estimate;
    return status;
}

void {{ prefix }}_control_law(const {{ prefix }}_measurement *y, const {{ prefix }}_observer *observer,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command) {
    real u[{{ layout.command.size }}];
{{ macros.kernel_call(prefix, calls.control_law) }}{% for f in layout.command.fields %}
    command->{{ f.name }} = u[{{ layout.command.offset(f.name) }}];
{% endfor %}
}

{% include "reference.c" %}

void {{ prefix }}_step_batch(size_t n, {{ prefix }}_observer *observer, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command,
                        {{ prefix }}_status *status) {
    size_t i;
    for (i = 0; i < n; ++i) {
        {{ prefix }}_status s = {{ prefix }}_step(&observer[i], &y[i], &ref[i], &command[i]);
        if (status != NULL) {
            status[i] = s;
        }
    }
}

void {{ prefix }}_control_law_batch(size_t n, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_observer *observer, const {{ prefix }}_reference *ref,
                        {{ prefix }}_command *command) {
    size_t i;
    for (i = 0; i < n; ++i) {
        {{ prefix }}_control_law(&y[i], &observer[i], &ref[i], &command[i]);
    }
}

void {{ prefix }}_reference_batch(size_t n, const real *t, {{ prefix }}_reference *ref, real (*pd4)[2]) {
    size_t i;
    for (i = 0; i < n; ++i) {
        {{ prefix }}_reference_at(t[i], &ref[i], pd4 != NULL ? pd4[i] : NULL);
    }
}
