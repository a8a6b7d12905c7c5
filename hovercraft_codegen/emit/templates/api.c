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
    if (!measurement_finite(y)) {
        memset(observer, 0, sizeof *observer);
        return {{ PREFIX }}_INVALID_INPUT;
    }
{{ macros.kernel_call(prefix, calls.init) }}    return {{ PREFIX }}_OK;
}

{{ prefix }}_status {{ prefix }}_step({{ prefix }}_observer *observer, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command) {
    real u[{{ layout.command.size }}], applied[{{ layout.command.size }}];
    {{ prefix }}_observer next_estimate, *next = &next_estimate;
    {{ prefix }}_status status = {{ PREFIX }}_OK;
{% if unchecked %}
    if (!({{ macros.finite_test(unchecked) }})) {
        safe_command(command);
        return {{ PREFIX }}_INVALID_INPUT;
    }
{% endif %}
{{ macros.kernel_call(prefix, calls.step) }}    /* Any input not tested above reaches u or next through operations that carry NaN and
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
