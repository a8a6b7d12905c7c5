{#- The reference p_d .. p_d'''' at a time kept precise on long flights (see emit/reference.py):
    phases and loops counted in 64-bit fractions of a turn, pieces in their own local time. -#}
{% import "macros.jinja" as macros %}
{% set R = reference %}
{% set abs = "fabsf" if single else "fabs" %}
/* ---- reference: p_d .. p_d'''' at (ticks, offset), precise on long flights ---- */

typedef unsigned long long turns64; /* a fraction of one turn (or one loop): 2^64 is one */

#define TICK_PERIOD {{ macros.literal(1.0 / rate_hz, single) }}
#define OFFSET_LIMIT {{ macros.literal(2.0 ** 30 / rate_hz, single) }} /* s, 2^30 ticks */

/* t as whole ticks and an offset in [0, 1/rate); 0 when t->offset is not finite or
 * beyond OFFSET_LIMIT (the ticks may then overflow). */
static int normalised_time(const {{ prefix }}_time *t, long *ticks, real *offset) {
    real shift;
    long whole;
    if (!({{ abs }}(t->offset) < OFFSET_LIMIT)) {
        return 0;
    }
    shift = t->offset * {{ PREFIX }}_RATE_HZ;
    whole = (long)shift;
    if ((real)whole > shift) {
        whole -= 1;
    }
    *ticks = t->ticks + whole;
    *offset = t->offset - (real)whole * TICK_PERIOD;
    if (*offset < {{ macros.literal(0, single) }}) {
        *offset = {{ macros.literal(0, single) }};
    }
    return 1;
}
{% if (R.form == "phases" and R.phases > 0) or (R.form == "pieces" and R.closed) %}

/* x - floor(x) as a fraction of a turn (|x| < 2^31) */
static turns64 fraction_turns(real x) {
    real f, high;
    unsigned long hi, lo;
    if (!({{ abs }}(x) < {{ macros.literal(2.0 ** 31, single) }})) {
        return 0;
    }
    f = x - (real)(long)x;
    if (f < {{ macros.literal(0, single) }}) {
        f += {{ macros.literal(1, single) }};
    }
    if (!(f < {{ macros.literal(1, single) }})) {
        f = {{ macros.literal(0, single) }};
    }
    high = f * {{ macros.literal(2.0 ** 32, single) }};
    hi = (unsigned long)high;  /* exact: high is a whole number from 2^24 on */
    lo = (unsigned long)((high - (real)hi) * {{ macros.literal(2.0 ** 32, single) }});
    return ((turns64)hi << 32) | lo;
}

/* ticks × per_tick (modulo one turn, exactly) plus the offset's part */
static turns64 turns_at(long ticks, real offset, turns64 per_tick, real per_second) {
    return (turns64)ticks * per_tick + fraction_turns(offset * per_second);
}
{% endif %}
{% if R.form == "constant" %}

/* a constant reference: p_d and its (zero) derivatives */
static const real CONSTANT[{{ width }}] = { {% for v in R["values"] %}{{ macros.literal(v, single) }}{{ ", " if not loop.last }}{% endfor %} };

static void reference_derivatives(long ticks, real offset, real derivatives[{{ width }}]) {
    size_t i;
    (void)ticks;
    (void)offset;
    for (i = 0; i < {{ width }}; ++i) {
        derivatives[i] = CONSTANT[i];
    }
}
{% elif R.form == "phases" %}

/* the phases θ_i = ω_i t (mod 2π) in turns: per tick (of 2^64) and per second */
static const turns64 PHASE_PER_TICK[{{ R.phases }}] = { {{ R.phase_per_tick|join(", ") }} };
static const real PHASE_PER_SECOND[{{ R.phases }}] = { {% for w in R.phase_per_second %}{{ macros.literal(w, single) }}{{ ", " if not loop.last }}{% endfor %} };

static void reference_derivatives(long ticks, real offset, real derivatives[{{ width }}]) {
    real theta[{{ R.phases }}];
    size_t i;
    for (i = 0; i < {{ R.phases }}; ++i) {
        turns64 turns = turns_at(ticks, offset, PHASE_PER_TICK[i], PHASE_PER_SECOND[i]);
        theta[i] = (real)turns * {{ macros.literal(6.283185307179586 / 2.0 ** 64, single) }};
    }
{{ macros.kernel_call(prefix, calls.reference) }}}
{% elif R.form == "time" %}

/* t enters otherwise than through periodic functions of ω t + b: evaluated at t itself */
static void reference_derivatives(long ticks, real offset, real derivatives[{{ width }}]) {
    real t = (real)ticks * TICK_PERIOD + offset;
{{ macros.kernel_call(prefix, calls.reference) }}}
{% else %}

/* minimum-snap pieces: p_d = sum_i COEFFICIENTS[k][axis][i] sigma^i, sigma = t - (midpoint k) */
static const real COEFFICIENTS[{{ R.pieces }}][2][{{ R.terms }}] = {
{% for piece in R.coefficients %}
    { {% for axis in piece %}{ {% for c in axis %}{{ macros.literal(c, single) }}{{ ", " if not loop.last }}{% endfor %} }{{ ", " if not loop.last }}{% endfor %} }{{ "," if not loop.last }}
{% endfor %}
};
/* d^d/dsigma^d of sigma^i is FALLING[d][i] sigma^(i-d) */
static const real FALLING[{{ R.orders }}][{{ R.terms }}] = {
{% for row in R.falling %}
    { {% for c in row %}{{ macros.literal(c, single) }}{{ ", " if not loop.last }}{% endfor %} }{{ "," if not loop.last }}
{% endfor %}
};

static void polynomial(const real c[2][{{ R.terms }}], real sigma, real derivatives[{{ width }}]) {
    size_t order, axis;
    int i;
    for (order = 0; order < {{ R.orders }}; ++order) {
        for (axis = 0; axis < 2; ++axis) {
            real value = {{ macros.literal(0, single) }};
            for (i = {{ R.terms - 1 }}; i >= (int)order; --i) {
                value = value * sigma + c[axis][i] * FALLING[order][i];
            }
            derivatives[2 * order + axis] = value;
        }
    }
}
{% if R.closed %}

/* a closed loop of period {{ R.period }} s: the time since knot 0 in turns of the loop */
#define LOOP_PER_TICK {{ R.loop_per_tick }}
#define LOOP_PER_SECOND {{ macros.literal(R.loop_per_second, single) }}
#define LOOP_START {{ R.start_turns }}
#define SECONDS_PER_TURN {{ macros.literal(R.seconds_per_turn, single) }}
static const turns64 KNOT_TURNS[{{ R.pieces }}] = { {{ R.knot_turns|join(", ") }} };
static const turns64 MIDDLE_TURNS[{{ R.pieces }}] = { {{ R.middle_turns|join(", ") }} };

static void reference_derivatives(long ticks, real offset, real derivatives[{{ width }}]) {
    turns64 u = turns_at(ticks, offset, LOOP_PER_TICK, LOOP_PER_SECOND) - LOOP_START;
    size_t low = 0, high = {{ R.pieces }};
    real sigma;
    while (high - low > 1) {  /* the last piece whose first knot is at or before u */
        size_t middle = (low + high) / 2;
        if (u < KNOT_TURNS[middle]) {
            high = middle;
        } else {
            low = middle;
        }
    }
    if (u >= MIDDLE_TURNS[low]) {
        sigma = (real)(u - MIDDLE_TURNS[low]) * SECONDS_PER_TURN;
    } else {
        sigma = -((real)(MIDDLE_TURNS[low] - u) * SECONDS_PER_TURN);
    }
    polynomial(COEFFICIENTS[low], sigma, derivatives);
}
{% else %}

/* knots and midpoints of the pieces as (ticks, offset in [0, 1/rate)) */
static const long KNOT_TICKS[{{ R.pieces + 1 }}] = { {{ R.knot_ticks|join(", ") }} };
static const real KNOT_OFFSET[{{ R.pieces + 1 }}] = { {% for o in R.knot_offsets %}{{ macros.literal(o, single) }}{{ ", " if not loop.last }}{% endfor %} };
static const long MIDDLE_TICKS[{{ R.pieces }}] = { {{ R.middle_ticks|join(", ") }} };
static const real MIDDLE_OFFSET[{{ R.pieces }}] = { {% for o in R.middle_offsets %}{{ macros.literal(o, single) }}{{ ", " if not loop.last }}{% endfor %} };
/* held before the first knot and after the last: at rest */
static const real HELD[2][2] = { { {{ macros.literal(R.first[0], single) }}, {{ macros.literal(R.first[1], single) }} }, { {{ macros.literal(R.last[0], single) }}, {{ macros.literal(R.last[1], single) }} } };

static int before_knot(long ticks, real offset, size_t k) {
    return ticks < KNOT_TICKS[k] || (ticks == KNOT_TICKS[k] && offset < KNOT_OFFSET[k]);
}

static void reference_derivatives(long ticks, real offset, real derivatives[{{ width }}]) {
    size_t low = 0, high = {{ R.pieces }}, i;
    real sigma;
    int first = before_knot(ticks, offset, 0);
    if (first || !before_knot(ticks, offset, {{ R.pieces }})) {
        for (i = 0; i < {{ width }}; ++i) {
            derivatives[i] = i < 2 ? HELD[first ? 0 : 1][i] : {{ macros.literal(0, single) }};
        }
        return;
    }
    while (high - low > 1) {  /* knot low <= t < knot high */
        size_t middle = (low + high) / 2;
        if (before_knot(ticks, offset, middle)) {
            high = middle;
        } else {
            low = middle;
        }
    }
    sigma = (real)(ticks - MIDDLE_TICKS[low]) * TICK_PERIOD + (offset - MIDDLE_OFFSET[low]);
    polynomial(COEFFICIENTS[low], sigma, derivatives);
}
{% endif %}
{% endif %}

void {{ prefix }}_reference_at_time(const {{ prefix }}_time *t, {{ prefix }}_reference *ref, real pd4[2]) {
    real derivatives[{{ width }}];
    long ticks;
    real offset;
    size_t i;
    if (normalised_time(t, &ticks, &offset)) {
        reference_derivatives(ticks, offset, derivatives);
    } else {
        for (i = 0; i < {{ width }}; ++i) {
            derivatives[i] = NAN;
        }
    }
    for (i = 0; i < {{ extra }}; ++i) {
{% for f in layout.reference.fields %}
{% set at = layout.reference.offset(f.name) %}
        ref->{{ f.name }}[i] = derivatives[{{ "%d + "|format(at) if at else "" }}i];
{% endfor %}
        if (pd4 != NULL) {
            pd4[i] = derivatives[{{ layout.reference.size }} + i];
        }
    }
}

void {{ prefix }}_reference_at(real t, {{ prefix }}_reference *ref, real pd4[2]) {
    {{ prefix }}_time time;
    time.ticks = 0;
    time.offset = t;
    {{ prefix }}_reference_at_time(&time, ref, pd4);
}
