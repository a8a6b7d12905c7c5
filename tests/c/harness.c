/*
 * Test harness of the generated controller's C API (generated/hovercraft.h, or
 * generated/hovercraft_f32.h with -DHARNESS_F32), run by tests/test_generated_c.py:
 *
 *   gcc -std=c99 -g -fsanitize=address,undefined -fno-sanitize-recover=all -Igenerated \
 *       -DREF_DX=1.1 -DREF_DY=1.2 -DREF_RX=1.0 -DREF_RY=1.0 -DREF_CX=0.0 -DREF_CY=-0.2 \
 *       -DTORQUE_LIMIT=0.2 tests/c/harness.c generated/hovercraft.c -lm -pthread
 *
 * The REF_* macros are the design's ellipse (defaults: design/hovercraft.toml); TORQUE_LIMIT
 * is the design's limits.torque_max (INFINITY for none), which the kernels clip the torque
 * to: the header has no macro of it, as no program built from the generated C uses one.
 * Exit status 0 and nothing on stderr when every check passes; each failed check prints
 * one line on stderr and the exit status is 1.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef HARNESS_F32
#include "hovercraft_f32.h"
#define API(name) hovercraft_f32_##name
#define FLAG(name) HOVERCRAFT_F32_##name
#define VARIANT "float"
#define REF_TOL 2e-5 /* float32 evaluation of the ellipse at t <= 60 s */
#define BIG 3e38
#else
#include "hovercraft.h"
#define API(name) hovercraft_##name
#define FLAG(name) HOVERCRAFT_##name
#define VARIANT "double"
#define REF_TOL 1e-12
#define BIG 1e308
#endif

#ifndef REF_DX
#define REF_DX 1.1
#define REF_DY 1.2
#define REF_RX 1.0
#define REF_RY 1.0
#define REF_CX 0.0
#define REF_CY (-0.2)
#endif

typedef API(real) real;
typedef API(measurement) measurement;
typedef API(reference) reference;
typedef API(observer) observer;
typedef API(command) command;
typedef API(status) status_t;

#ifndef TORQUE_LIMIT
#error "TORQUE_LIMIT: the design's limits.torque_max (-DTORQUE_LIMIT=...)"
#endif
#define TORQUE_MAX ((real)(TORQUE_LIMIT)) /* in the variant's precision, as the kernels clip */

#define N_MEASUREMENT 4
#define N_REFERENCE 8
#define N_OBSERVER 9 /* the estimates; `missed` follows them */

static long checks = 0;
static long failures = 0;

#define CHECK(cond, ...)                                                           \
    do {                                                                           \
        ++checks;                                                                  \
        if (!(cond)) {                                                             \
            if (failures < 20) {                                                   \
                fprintf(stderr, "%s:%d: [%s] check failed: %s: ", __FILE__,       \
                        __LINE__, VARIANT, #cond);                                 \
                fprintf(stderr, __VA_ARGS__);                                      \
                fputc('\n', stderr);                                               \
            }                                                                      \
            ++failures;                                                            \
        }                                                                          \
    } while (0)

/* xorshift64*: deterministic, per-stream state (no hidden globals). */
static double uniform(uint64_t *state, double low, double high) {
    uint64_t x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    return low + (high - low) * (double)((x * 2685821657736338717ULL) >> 11) / 9007199254740992.0;
}

/* The structs are arrays of reals: view them as such to set field k. */
static real *field(void *object, size_t k) { return (real *)object + k; }

static int finite_all(const void *object, size_t count) {
    size_t i;
    for (i = 0; i < count; ++i) {
        if (!isfinite(((const real *)object)[i])) {
            return 0;
        }
    }
    return 1;
}

static real clip(real value, real low, real high) {
    return value < low ? low : (value > high ? high : value);
}

static void random_measurement(uint64_t *rng, measurement *y) {
    y->p[0] = (real)uniform(rng, -3, 3);
    y->p[1] = (real)uniform(rng, -3, 3);
    y->psi = (real)uniform(rng, -4, 4);
    y->omega = (real)uniform(rng, -3, 3);
}

static void random_reference(uint64_t *rng, reference *ref) {
    size_t k;
    for (k = 0; k < N_REFERENCE; ++k) {
        *field(ref, k) = (real)uniform(rng, -2, 2);
    }
}

static void random_observer(uint64_t *rng, observer *obs) {
    obs->p_hat[0] = (real)uniform(rng, -3, 3);
    obs->p_hat[1] = (real)uniform(rng, -3, 3);
    obs->v_hat[0] = (real)uniform(rng, -2, 2);
    obs->v_hat[1] = (real)uniform(rng, -2, 2);
    obs->fv_hat[0] = (real)uniform(rng, -1, 1);
    obs->fv_hat[1] = (real)uniform(rng, -1, 1);
    obs->psi_hat = (real)uniform(rng, -3.14, 3.14);
    obs->omega_hat = (real)uniform(rng, -3, 3);
    obs->fomega_hat = (real)uniform(rng, -1, 1);
}

/* ---- init ------------------------------------------------------------------------ */

static void test_init(void) {
    measurement y = {{1.5, -0.5}, 3.5, 0.25};
    observer obs;
    status_t status;
    size_t k;
    memset(&obs, 0x5a, sizeof obs);
    status = API(init)(&obs, &y);
    CHECK(status == FLAG(OK), "status %d", status);
    CHECK(obs.p_hat[0] == y.p[0] && obs.p_hat[1] == y.p[1], "p_hat %g %g",
          (double)obs.p_hat[0], (double)obs.p_hat[1]);
    CHECK(fabs((double)obs.psi_hat - (3.5 - 2 * 3.141592653589793)) < 1e-6,
          "psi_hat %g (3.5 wrapped)", (double)obs.psi_hat);
    CHECK(obs.omega_hat == y.omega, "omega_hat %g", (double)obs.omega_hat);
    CHECK(obs.v_hat[0] == 0 && obs.v_hat[1] == 0 && obs.fv_hat[0] == 0 && obs.fv_hat[1] == 0 &&
              obs.fomega_hat == 0, "estimates not zeroed");
    for (k = 0; k < N_MEASUREMENT * 3; ++k) {
        measurement bad = y;
        const real values[3] = {(real)NAN, (real)INFINITY, (real)-INFINITY};
        *field(&bad, k / 3) = values[k % 3];
        memset(&obs, 0x5a, sizeof obs);
        status = API(init)(&obs, &bad);
        CHECK(status == FLAG(INVALID_INPUT), "init field %zu value %g: status %d", k / 3,
              (double)values[k % 3], status);
        CHECK(finite_all(&obs, N_OBSERVER) && obs.p_hat[0] == 0 && obs.psi_hat == 0 &&
                  obs.fomega_hat == 0, "init field %zu: state not zeroed", k / 3);
    }
}

/* ---- many steps with random finite inputs ---------------------------------------- */

/* What the estimate predicts of the measurement (the coasting step's law reads this). */
static measurement predicted(const observer *obs) {
    measurement y;
    y.p[0] = obs->p_hat[0];
    y.p[1] = obs->p_hat[1];
    y.psi = obs->psi_hat;
    y.omega = obs->omega_hat;
    return y;
}

/* Whether the gate refuses y: |p - p_hat| > INNOVATION_GATE while missed < MAX_COAST. */
static int gate_refuses(const measurement *y, const observer *obs) {
    const double dx = (double)y->p[0] - (double)obs->p_hat[0];
    const double dy = (double)y->p[1] - (double)obs->p_hat[1];
    return FLAG(INNOVATION_GATE) > 0 && obs->missed < FLAG(MAX_COAST) &&
           hypot(dx, dy) > (double)FLAG(INNOVATION_GATE) * (1 + 1e-6);
}

static void check_step(const measurement *y, const observer *before, const reference *ref,
                       const observer *after, const command *cmd, status_t status) {
    const int coasting = (status & FLAG(COASTING)) != 0;
    const measurement seen = coasting ? predicted(before) : *y;
    const status_t link = coasting ? FLAG(COASTING) | FLAG(GATED) : 0;
    command raw;
    API(control_law)(&seen, before, ref, &raw);
    CHECK((status & ~(FLAG(THRUST_SATURATED) | FLAG(TORQUE_SATURATED))) == link, "status %d",
          status);
    if (gate_refuses(y, before)) {
        CHECK(coasting, "a measurement beyond the gate was accepted: status %d", status);
    }
    CHECK(after->missed == (coasting ? before->missed + 1 : 0), "missed %g after %g",
          (double)after->missed, (double)before->missed);
    CHECK(finite_all(cmd, 2) && finite_all(after, N_OBSERVER), "non-finite result");
    CHECK(cmd->thrust >= FLAG(THRUST_MIN) && cmd->thrust <= FLAG(THRUST_MAX), "thrust %g",
          (double)cmd->thrust);
    CHECK(fabs((double)cmd->torque) <= (double)TORQUE_MAX, "torque %g",
          (double)cmd->torque);
    CHECK(cmd->thrust == clip(raw.thrust, FLAG(THRUST_MIN), FLAG(THRUST_MAX)),
          "thrust %g vs law %g", (double)cmd->thrust, (double)raw.thrust);
    CHECK(cmd->torque == clip(raw.torque, -TORQUE_MAX, TORQUE_MAX),
          "torque %g vs law %g", (double)cmd->torque, (double)raw.torque);
    CHECK(!(status & FLAG(THRUST_SATURATED)) == (raw.thrust == cmd->thrust),
          "thrust flag %d, law %g applied %g", status, (double)raw.thrust, (double)cmd->thrust);
    CHECK(!(status & FLAG(TORQUE_SATURATED)) == (raw.torque == cmd->torque),
          "torque flag %d, law %g applied %g", status, (double)raw.torque, (double)cmd->torque);
    CHECK(after->psi_hat >= (real)-3.14159266 && after->psi_hat <= (real)3.14159266,
          "psi_hat %g outside [-pi, pi]", (double)after->psi_hat);
}

static void test_random_steps(long count) {
    uint64_t rng = 0x9e3779b97f4a7c15ULL;
    observer obs;
    measurement y;
    reference ref;
    command cmd;
    long i, saturated[2] = {0, 0};
    random_measurement(&rng, &y);
    CHECK(API(init)(&obs, &y) == FLAG(OK), "init");
    for (i = 0; i < count; ++i) {
        observer before;
        measurement y_copy;
        reference ref_copy;
        status_t status;
        if (i % 1000 == 999) {
            random_observer(&rng, &obs); /* also from states the loop would not reach */
        }
        random_measurement(&rng, &y);
        if (i % 4 == 0 || i % 4 == 1) {
            random_reference(&rng, &ref);
        } else {
            API(reference_at)((real)uniform(&rng, 0, 60), &ref, NULL);
        }
        if (i % 4 == 3) { /* close to the reference: mostly unsaturated */
            y.p[0] = ref.pd[0] + (real)uniform(&rng, -0.05, 0.05);
            y.p[1] = ref.pd[1] + (real)uniform(&rng, -0.05, 0.05);
            y.psi = (real)atan2((double)ref.pd1[1], (double)ref.pd1[0]);
            y.omega = (real)uniform(&rng, -0.2, 0.2);
            obs.v_hat[0] = ref.pd1[0];
            obs.v_hat[1] = ref.pd1[1];
            obs.fv_hat[0] = obs.fv_hat[1] = obs.fomega_hat = 0;
        }
        before = obs;
        y_copy = y;
        ref_copy = ref;
        memset(&cmd, 0x5a, sizeof cmd);
        status = API(step)(&obs, &y, &ref, &cmd);
        check_step(&y, &before, &ref, &obs, &cmd, status);
        CHECK(memcmp(&y, &y_copy, sizeof y) == 0 && memcmp(&ref, &ref_copy, sizeof ref) == 0,
              "step changed its inputs");
        saturated[0] += (status & FLAG(THRUST_SATURATED)) != 0;
        saturated[1] += (status & FLAG(TORQUE_SATURATED)) != 0;
    }
    /* the ranges exercise both the saturated and the unsaturated branches */
    CHECK(saturated[0] > 0 && saturated[0] < count, "thrust saturated %ld of %ld",
          saturated[0], count);
    CHECK(saturated[1] > 0 && saturated[1] < count, "torque saturated %ld of %ld",
          saturated[1], count);
    printf("[%s] %ld random steps: thrust saturated %ld, torque saturated %ld\n", VARIANT, count,
           saturated[0], saturated[1]);
}

/* ---- non-finite input in every field --------------------------------------------- */

static void expect_rejected(const observer *obs_in, const measurement *y, const reference *ref,
                            const char *what, size_t k, real value) {
    observer obs = *obs_in, snapshot = *obs_in;
    command cmd;
    status_t status;
    memset(&cmd, 0x5a, sizeof cmd);
    status = API(step)(&obs, y, ref, &cmd);
    CHECK(status == FLAG(INVALID_INPUT), "%s[%zu] = %g: status %d", what, k, (double)value,
          status);
    CHECK(cmd.thrust == clip((real)0, FLAG(THRUST_MIN), FLAG(THRUST_MAX)) && cmd.torque == 0,
          "%s[%zu] = %g: command %g %g", what, k, (double)value, (double)cmd.thrust,
          (double)cmd.torque);
    CHECK(memcmp(&obs, &snapshot, sizeof obs) == 0, "%s[%zu] = %g: observer changed", what, k,
          (double)value);
}

/* A missing measurement (NULL, or a non-finite field) coasts: the same as NULL. */
static void expect_missing(const observer *obs_in, const measurement *y, const reference *ref,
                           size_t k, real value) {
    observer obs = *obs_in, without = *obs_in;
    command cmd, cmd_without;
    status_t status = API(step)(&obs, y, ref, &cmd);
    status_t expected = API(step)(&without, NULL, ref, &cmd_without);
    CHECK(status == expected && (status & FLAG(COASTING)) && !(status & FLAG(GATED)),
          "measurement[%zu] = %g: status %d, with NULL %d", k, (double)value, status, expected);
    CHECK(memcmp(&obs, &without, sizeof obs) == 0 && memcmp(&cmd, &cmd_without, sizeof cmd) == 0,
          "measurement[%zu] = %g: not the step without a measurement", k, (double)value);
    CHECK(obs.missed == obs_in->missed + 1, "measurement[%zu]: missed %g", k, (double)obs.missed);
}

/* MAX_COAST ticks without a measurement coast, the next gives the safe command (observer
 * untouched); a returning measurement is accepted whatever its innovation. */
static void test_coast_then_safe(void) {
    measurement y = {{0.3, -0.1}, 0.2, 0.0}, far = {{5.0, 5.0}, 0.2, 0.0};
    reference ref;
    observer obs, snapshot;
    command cmd;
    status_t status = 0;
    long k;
    API(reference_at)((real)0.5, &ref, NULL);
    API(init)(&obs, &y);
    for (k = 0; k < (long)FLAG(MAX_COAST); ++k) {
        status = API(step)(&obs, NULL, &ref, &cmd);
        CHECK(status & FLAG(COASTING), "tick %ld without a measurement: status %d", k, status);
    }
    snapshot = obs;
    status = API(step)(&obs, NULL, &ref, &cmd);
    CHECK(status == FLAG(SAFE), "after MAX_COAST ticks: status %d", status);
    CHECK(cmd.thrust == clip((real)0, FLAG(THRUST_MIN), FLAG(THRUST_MAX)) && cmd.torque == 0,
          "safe command %g %g", (double)cmd.thrust, (double)cmd.torque);
    CHECK(memcmp(&obs, &snapshot, sizeof obs) == 0, "the safe tick changed the observer");
    status = API(step)(&obs, &far, &ref, &cmd);
    CHECK(!(status & (FLAG(COASTING) | FLAG(GATED) | FLAG(SAFE))) && obs.missed == 0,
          "a measurement after MAX_COAST missing ticks: status %d, missed %g", status,
          (double)obs.missed);
}

static void test_non_finite(void) {
    const real values[3] = {(real)NAN, (real)INFINITY, (real)-INFINITY};
    uint64_t rng = 12345;
    observer obs;
    measurement y;
    reference ref;
    size_t k, v;
    random_measurement(&rng, &y);
    random_reference(&rng, &ref);
    API(init)(&obs, &y);
    random_observer(&rng, &obs);
    for (v = 0; v < 3; ++v) {
        for (k = 0; k < N_MEASUREMENT; ++k) {
            measurement bad = y;
            *field(&bad, k) = values[v];
            expect_missing(&obs, &bad, &ref, k, values[v]);
        }
        for (k = 0; k < N_REFERENCE; ++k) {
            reference bad = ref;
            *field(&bad, k) = values[v];
            expect_rejected(&obs, &y, &bad, "reference", k, values[v]);
        }
        for (k = 0; k < N_OBSERVER; ++k) {
            observer bad = obs;
            *field(&bad, k) = values[v];
            expect_rejected(&bad, &y, &ref, "observer", k, values[v]);
        }
    }
    /* finite input whose command overflows */
    {
        measurement far = y;
        reference away = ref;
        far.p[0] = (real)BIG;
        away.pd[0] = (real)-BIG;
        away.pd1[0] = (real)-BIG;
        expect_rejected(&obs, &far, &away, "overflow", 0, far.p[0]);
    }
}

/* ---- batch functions --------------------------------------------------------------- */

#define BATCH 64

static void test_batches(void) {
    uint64_t rng = 777;
    observer obs[BATCH], expected_obs[BATCH];
    measurement y[BATCH];
    reference ref[BATCH], refs_null[BATCH], refs_single[BATCH];
    command cmd[BATCH], expected_cmd[BATCH], law[BATCH];
    status_t status[BATCH], expected_status[BATCH];
    real t[BATCH], pd4[BATCH][2];
    size_t i;
    for (i = 0; i < BATCH; ++i) {
        random_measurement(&rng, &y[i]);
        random_reference(&rng, &ref[i]);
        random_observer(&rng, &obs[i]);
        t[i] = (real)uniform(&rng, 0, 60);
    }
    *field(&y[5], 2) = (real)NAN; /* one invalid row among valid ones */
    memcpy(expected_obs, obs, sizeof obs);
    for (i = 0; i < BATCH; ++i) {
        expected_status[i] = API(step)(&expected_obs[i], &y[i], &ref[i], &expected_cmd[i]);
        API(control_law)(&y[i], &obs[i], &ref[i], &law[i]);
    }
    {
        observer copy[BATCH];
        command cmd_copy[BATCH];
        memcpy(copy, obs, sizeof obs);
        API(step_batch)(BATCH, copy, y, ref, cmd_copy, status);
        CHECK(memcmp(copy, expected_obs, sizeof copy) == 0, "step_batch observers");
        CHECK(memcmp(cmd_copy, expected_cmd, sizeof cmd_copy) == 0, "step_batch commands");
        CHECK(memcmp(status, expected_status, sizeof status) == 0, "step_batch status");
        CHECK(status[5] & FLAG(COASTING), "row without a measurement: status %d", status[5]);
        memcpy(copy, obs, sizeof obs);
        API(step_batch)(BATCH, copy, y, ref, cmd_copy, NULL); /* status may be NULL */
        CHECK(memcmp(copy, expected_obs, sizeof copy) == 0, "step_batch without status");
        API(step_batch)(0, copy, y, ref, cmd_copy, status);
        CHECK(memcmp(copy, expected_obs, sizeof copy) == 0, "step_batch of 0 rows");
    }
    API(control_law_batch)(BATCH, y, obs, ref, cmd);
    CHECK(memcmp(cmd, law, sizeof cmd) == 0, "control_law_batch");
    API(reference_batch)(BATCH, t, refs_null, NULL);
    for (i = 0; i < BATCH; ++i) {
        pd4[i][0] = pd4[i][1] = (real)-999;
    }
    API(reference_batch)(BATCH, t, ref, pd4);
    for (i = 0; i < BATCH; ++i) {
        real single_pd4[2];
        API(reference_at)(t[i], &refs_single[i], single_pd4);
        CHECK(memcmp(single_pd4, pd4[i], sizeof single_pd4) == 0, "reference_batch pd4 row %zu",
              i);
    }
    CHECK(memcmp(ref, refs_single, sizeof ref) == 0, "reference_batch");
    CHECK(memcmp(refs_null, refs_single, sizeof ref) == 0, "reference_batch with pd4 NULL");
}

/* ---- reentrancy: two vehicles interleaved, and in two threads -------------------- */

#define RUN 2000

typedef struct {
    uint64_t seed;
    command cmd[RUN];
    status_t status[RUN];
    observer final;
} run_t;

/* Inputs of step i of a run: a function of (seed, i) only. */
static void run_inputs(uint64_t seed, long i, measurement *y, reference *ref) {
    uint64_t rng = seed ^ (0x9e3779b97f4a7c15ULL * (uint64_t)(i + 1));
    real t = (real)(i / 45.0);
    API(reference_at)(t, ref, NULL);
    y->p[0] = ref->pd[0] + (real)uniform(&rng, -0.3, 0.3);
    y->p[1] = ref->pd[1] + (real)uniform(&rng, -0.3, 0.3);
    y->psi = (real)(0.01 * (double)i + uniform(&rng, -0.05, 0.05));
    y->omega = (real)uniform(&rng, -1, 1);
}

static void run_start(run_t *run, observer *obs) {
    measurement y;
    reference ref;
    run_inputs(run->seed, 0, &y, &ref);
    API(init)(obs, &y);
}

static void run_step(run_t *run, observer *obs, long i) {
    measurement y;
    reference ref;
    run_inputs(run->seed, i, &y, &ref);
    run->status[i] = API(step)(obs, &y, &ref, &run->cmd[i]);
}

static void *run_alone(void *arg) {
    run_t *run = arg;
    observer obs;
    long i;
    run_start(run, &obs);
    for (i = 0; i < RUN; ++i) {
        run_step(run, &obs, i);
    }
    run->final = obs;
    return NULL;
}

static int same_run(const run_t *a, const run_t *b) {
    return memcmp(a->cmd, b->cmd, sizeof a->cmd) == 0 &&
           memcmp(a->status, b->status, sizeof a->status) == 0 &&
           memcmp(&a->final, &b->final, sizeof a->final) == 0;
}

static void test_reentrancy(void) {
    static run_t alone[2], interleaved[2], threaded[2];
    observer obs[2];
    pthread_t threads[2];
    long i;
    int v;
    for (v = 0; v < 2; ++v) {
        alone[v].seed = interleaved[v].seed = threaded[v].seed = 1000 + (uint64_t)v;
        run_alone(&alone[v]);
        run_start(&interleaved[v], &obs[v]);
    }
    CHECK(!same_run(&alone[0], &alone[1]), "the two vehicles should differ");
    for (i = 0; i < RUN; ++i) {
        run_step(&interleaved[0], &obs[0], i);
        run_step(&interleaved[1], &obs[1], i);
    }
    for (v = 0; v < 2; ++v) {
        interleaved[v].final = obs[v];
        CHECK(same_run(&alone[v], &interleaved[v]), "vehicle %d interleaved differs", v);
    }
    for (v = 0; v < 2; ++v) {
        CHECK(pthread_create(&threads[v], NULL, run_alone, &threaded[v]) == 0, "thread %d", v);
    }
    for (v = 0; v < 2; ++v) {
        pthread_join(threads[v], NULL);
        CHECK(same_run(&alone[v], &threaded[v]), "vehicle %d in a thread differs", v);
    }
}

/* ---- reference_at with pd4 NULL and non-NULL -------------------------------------- */

static void test_reference(void) {
    int i;
    double worst = 0;
    for (i = 0; i <= 600; ++i) {
        double t = 0.1 * i;
        double cx = cos(REF_RX * t), sx = sin(REF_RX * t), cy = cos(REF_RY * t),
               sy = sin(REF_RY * t);
        double rx = REF_RX, ry = REF_RY;
        double expected[10] = {
            REF_DX * cx + REF_CX, REF_DY * sy + REF_CY,
            -REF_DX * rx * sx, REF_DY * ry * cy,
            -REF_DX * rx * rx * cx, -REF_DY * ry * ry * sy,
            REF_DX * rx * rx * rx * sx, -REF_DY * ry * ry * ry * cy,
            REF_DX * rx * rx * rx * rx * cx, REF_DY * ry * ry * ry * ry * sy};
        reference with, without;
        real pd4[2] = {(real)-999, (real)-999};
        real got[10];
        int k;
        memset(&without, 0x5a, sizeof without);
        API(reference_at)((real)t, &with, pd4);
        API(reference_at)((real)t, &without, NULL);
        CHECK(memcmp(&with, &without, sizeof with) == 0, "t = %g: pd4 NULL changes ref", t);
        memcpy(got, &with, sizeof with);
        got[8] = pd4[0];
        got[9] = pd4[1];
        for (k = 0; k < 10; ++k) {
            double error = fabs((double)got[k] - expected[k]) / fmax(fabs(expected[k]), 1.0);
            worst = fmax(worst, error);
            CHECK(error <= REF_TOL, "t = %g component %d: %.17g vs %.17g", t, k, (double)got[k],
                  expected[k]);
        }
    }
    printf("[%s] reference_at: worst error %.3g\n", VARIANT, worst);
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 200000;
    test_init();
    test_random_steps(steps);
    test_non_finite();
    test_coast_then_safe();
    test_batches();
    test_reentrancy();
    test_reference();
    printf("[%s] %ld checks, %ld failed\n", VARIANT, checks, failures);
    return failures == 0 ? 0 : 1;
}
