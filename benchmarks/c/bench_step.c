/*
 * Time the generated controller in C: hovercraft_step (one tick: law, saturation,
 * observer update), hovercraft_control_law alone, hovercraft_init and
 * hovercraft_reference_at, the step with 3 ticks in 8 coasting (once the API coasts), with clock_gettime(CLOCK_MONOTONIC): the floors of the wrapper.
 *
 *   gcc -std=c99 -O2 -Igenerated benchmarks/c/bench_step.c generated/hovercraft.c -lm \
 *       -o bench_step && ./bench_step [steps] [repeats]
 *
 * -DBENCH_F32 times the float variant instead. The inputs cycle through 1024 precomputed
 * ticks along the design's reference (L1-resident), the observer state carries over from
 * tick to tick, and the commands feed a volatile sink so nothing is optimised away.
 * Prints one line per function: name, best and median ns per call over the repeats.
 */
#define _POSIX_C_SOURCE 200809L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#ifdef BENCH_F32
#include "hovercraft_f32.h"
#define API(name) hovercraft_f32_##name
#define VARIANT "float"
#else
#include "hovercraft.h"
#define API(name) hovercraft_##name
#define VARIANT "double"
#endif

typedef API(real) real;

#define TICKS 1024
#define MAX_REPEATS 64

static API(measurement) ys[TICKS];
static API(reference) refs[TICKS];
static volatile double sink;

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void prepare(void) {
    unsigned long seed = 12345;
    int i;
    for (i = 0; i < TICKS; ++i) {
        real t = (real)(i / 45.0);
        API(reference_at)(t, &refs[i], NULL);
        seed = seed * 6364136223846793005UL + 1442695040888963407UL;
        ys[i].p[0] = refs[i].pd[0] + (real)(((seed >> 33) % 1000) * 1e-4 - 0.05);
        ys[i].p[1] = refs[i].pd[1] + (real)(((seed >> 13) % 1000) * 1e-4 - 0.05);
        ys[i].psi = (real)atan2((double)refs[i].pd1[1], (double)refs[i].pd1[0]);
        ys[i].omega = (real)1.0;
    }
}

/* `lost` of every 8 ticks without a measurement (NULL): the step coasts through them. */
static double time_ticks(long steps, long lost) {
    API(observer) obs;
    API(command) cmd;
    double start, acc = 0;
    long i;
    API(init)(&obs, &ys[0]);
    start = now_ns();
    for (i = 0; i < steps; ++i) {
        int k = (int)(i & (TICKS - 1));
        int status = API(step)(&obs, (i & 7) < lost ? NULL : &ys[k], &refs[k], &cmd);
        acc += (double)cmd.thrust + (double)cmd.torque + status;
    }
    acc += (double)obs.psi_hat;
    sink = acc;
    return (now_ns() - start) / (double)steps;
}

static double time_step(long steps) { return time_ticks(steps, 0); }

#ifdef HOVERCRAFT_COASTING
static double time_step_lossy(long steps) { return time_ticks(steps, 3); }
#endif

static double time_control_law(long steps) {
    API(observer) obs;
    API(command) cmd;
    double start, acc = 0;
    long i;
    API(init)(&obs, &ys[0]);
    obs.v_hat[0] = (real)0.1;
    start = now_ns();
    for (i = 0; i < steps; ++i) {
        int k = (int)(i & (TICKS - 1));
        API(control_law)(&ys[k], &obs, &refs[k], &cmd);
        acc += (double)cmd.thrust + (double)cmd.torque;
        obs.fomega_hat = (real)(cmd.torque * (real)1e-9); /* a data dependency per call */
    }
    sink = acc;
    return (now_ns() - start) / (double)steps;
}

static double time_init(long steps) {
    API(observer) obs;
    double start, acc = 0;
    long i;
    start = now_ns();
    for (i = 0; i < steps; ++i) {
        int k = (int)(i & (TICKS - 1));
        acc += API(init)(&obs, &ys[k]) + (double)obs.psi_hat;
    }
    sink = acc;
    return (now_ns() - start) / (double)steps;
}

static double time_reference(long steps) {
    API(reference) ref;
    real pd4[2];
    double start, acc = 0;
    long i;
    start = now_ns();
    for (i = 0; i < steps; ++i) {
        API(reference_at)((real)(i & (TICKS - 1)) * (real)(1 / 45.0), &ref, pd4);
        acc += (double)ref.pd[0] + (double)pd4[1];
    }
    sink = acc;
    return (now_ns() - start) / (double)steps;
}

static void report(const char *name, double (*timer)(long), long steps, int repeats) {
    double samples[MAX_REPEATS];
    int r;
    timer(steps / 10 + 1); /* warm-up */
    for (r = 0; r < repeats; ++r) {
        samples[r] = timer(steps);
    }
    qsort(samples, (size_t)repeats, sizeof samples[0], compare);
    printf("%s %s %.3f %.3f %ld %d\n", VARIANT, name, samples[0], samples[repeats / 2], steps,
           repeats);
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 2000000L;
    int repeats = argc > 2 ? atoi(argv[2]) : 7;
    if (steps < 1 || repeats < 1 || repeats > MAX_REPEATS) {
        fprintf(stderr, "usage: %s [steps >= 1] [repeats 1..%d]\n", argv[0], MAX_REPEATS);
        return 2;
    }
    prepare();
    report("step", time_step, steps, repeats);
#ifdef HOVERCRAFT_COASTING
    report("step_lossy", time_step_lossy, steps, repeats);
#endif
    report("control_law", time_control_law, steps, repeats);
    report("init", time_init, steps, repeats);
    report("reference_at", time_reference, steps, repeats);
    return 0;
}
