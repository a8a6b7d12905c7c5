{% import "macros.jinja" as macros %}
{{ stamp }}
/*
 * Observer-based backstepping controller of an underactuated hovercraft,
 * for a fixed-rate loop at {{ "%g"|format(rate_hz) }} Hz ({{ scheme }} observer discretisation).
 *
 * Each tick:  status = {{ prefix }}_step(&observer, &measurement, &reference, &command);
 * then apply `command`. Start with {{ prefix }}_init(&observer, &first_measurement).
 *
 * All state lives in caller-provided structs: no heap, no mutable globals; any number
 * of vehicles can run in one process, from any number of threads.
 * Units: m, rad, s, N, N m. Frames: p, v, references inertial; psi from inertial x.
 * Build {{ prefix }}.c with IEEE arithmetic (no -ffast-math / -ffinite-math-only): the
 * rejection of non-finite input relies on NaN and infinities propagating; the check
 * below stops such a build.
 */
#ifndef {{ guard }}
#define {{ guard }}

#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__ > 0)
#error "{{ prefix }}.h needs IEEE arithmetic: under -ffast-math or -ffinite-math-only the compiler may assume no NaN or infinity and remove the rejection of non-finite input; build without them"
#endif

#include <math.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef {{ real }} {{ prefix }}_real;

{% for s in layout.structs %}
{{ macros.struct(prefix, s) }}
{% endfor %}
/** Status of init/step: a combination of these flags (0 is success). */
typedef int {{ prefix }}_status;
#define {{ PREFIX }}_OK 0
{% set column = 13 + PREFIX|length + layout.flags|map(attribute="name")|map("length")|max %}
{% for flag in layout.flags %}
{{ ("#define %s_%s %d"|format(PREFIX, flag.name, flag.bit)).ljust(column) }}/* {{ flag.doc }} */
{% endfor %}

#define {{ PREFIX }}_RATE_HZ {{ macros.literal(rate_hz, single) }}
#define {{ PREFIX }}_THRUST_MIN {{ macros.literal(limits.thrust_min, single) }}
#define {{ PREFIX }}_THRUST_MAX {{ macros.literal(limits.thrust_max, single) }}
#define {{ PREFIX }}_TORQUE_MAX {{ macros.literal(limits.torque_max, single) }}
#define {{ PREFIX }}_MAX_COAST {{ macros.literal(max_coast, single) }}  /* ticks of coasting before SAFE */
#define {{ PREFIX }}_INNOVATION_GATE {{ macros.literal(gate, single) }}  /* m; 0: no gate */

/** Observer state from a first measurement: p_hat = p, psi_hat = psi, omega_hat = omega,
 *  zero velocity and disturbance estimates, missed = 0. INVALID_INPUT (state zeroed) if y
 *  is NULL or not finite. */
{{ prefix }}_status {{ prefix }}_init({{ prefix }}_observer *observer, const {{ prefix }}_measurement *y);

/** One tick: the command from the current estimate and measurement (saturated to the
 *  limits), then the observer update for the next tick with the command actually applied.
 *  A missing measurement (y NULL, or any of its reals not finite) or one the gate refuses
 *  (GATED: |p - p_hat| > INNOVATION_GATE while missed < MAX_COAST) is coasted through for
 *  MAX_COAST ticks in a row (COASTING: the command from the observer's prediction, which
 *  advances with the model and the applied command, uncorrected); after that the safe
 *  command {clip(0), 0}, observer untouched, SAFE, until a measurement returns. The gate is
 *  lifted once MAX_COAST ticks have passed without a measurement, so a real jump of the
 *  position is accepted then. On a non-finite reference or state: the safe command,
 *  observer untouched, INVALID_INPUT. */
{{ prefix }}_status {{ prefix }}_step({{ prefix }}_observer *observer, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command);

/** The continuous-time control law (11), (14) alone, unsaturated. */
void {{ prefix }}_control_law(const {{ prefix }}_measurement *y, const {{ prefix }}_observer *observer,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command);

/** A time that keeps its precision on long flights: t = ticks / RATE_HZ + offset (s).
 *  A {{ real }} t loses it ({% if single %}at t = 86400 s a float resolves only 8 ms{% else %}at 86400 s a double resolves 1.5e-11 s{% endif %}); whole loop
 *  periods in a long do not, for 2^31 ticks ({{ "%.0f"|format(2 ** 31 / rate_hz / 86400) }} days). A loop passes {tick, 0}; offset
 *  may be any finite value below 2^30 ticks in size and is most precise in [0, 1/RATE_HZ). */
typedef struct {
    long ticks;
    {{ prefix }}_real offset;
} {{ prefix }}_time;

/** The design's reference ({{ reference_kind }}) p_d .. p_d''' at time t; pd4, if not NULL,
 *  receives p_d''''. NaN when the offset is not finite or not below 2^30 ticks in size
 *  ({{ "%.0f"|format(2 ** 30 / rate_hz) }} s).
{% if reference.form == "time" %}
 *  t enters this expression otherwise than through sin, cos, tan of w t + b, so it is
 *  evaluated at t in {{ real }}: on long flights its precision falls with that of t. */
{% else %}
 *  Periodic phases and loops are reduced exactly (64-bit fractions of a turn counted per
 *  tick), pieces of waypoints evaluated in their own local time: the float32 reference
 *  stays within 1e-5 m of the double one on flights of a day (measured at 1, 10, 24 h). */
{% endif %}
void {{ prefix }}_reference_at_time(const {{ prefix }}_time *t, {{ prefix }}_reference *ref,
                        {{ prefix }}_real pd4[2]);

/** The same at t (s), as {0, t}: as precise as t itself. */
void {{ prefix }}_reference_at({{ prefix }}_real t, {{ prefix }}_reference *ref, {{ prefix }}_real pd4[2]);

/** The same over arrays of n independent vehicles (status may be NULL; y may not: a
 *  vehicle without a measurement this tick has a NaN in its row). */
void {{ prefix }}_step_batch(size_t n, {{ prefix }}_observer *observer, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_reference *ref, {{ prefix }}_command *command,
                        {{ prefix }}_status *status);
void {{ prefix }}_control_law_batch(size_t n, const {{ prefix }}_measurement *y,
                        const {{ prefix }}_observer *observer, const {{ prefix }}_reference *ref,
                        {{ prefix }}_command *command);
void {{ prefix }}_reference_batch(size_t n, const {{ prefix }}_real *t, {{ prefix }}_reference *ref,
                        {{ prefix }}_real (*pd4)[2]);

#ifdef __cplusplus
}
#endif

#endif /* {{ guard }} */
