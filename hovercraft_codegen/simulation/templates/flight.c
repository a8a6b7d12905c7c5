/* The closed loop of a simulation, whole flights in C: for each run, tick by tick, the
 * measurement (delayed plant state plus noise and the link's faults, heading wrapped into
 * [-pi, pi)), one controller step, the actuators' lag, the scenario's disturbance at the integrator's stage times and the
 * plant's RK4 over the period with the command held. One call flies a batch of runs over
 * a range of ticks; nothing returns to Python in between.
 *
 * flight_config.h gives the sizes (from the layout table) and the plant's substeps;
 * flight_controller.h defines flight_controller_step() (the generated step of a design, or
 * the tuning step with the gains as inputs); plant_kernels.h is the CasADi plant. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "flight.h"
#include "flight_controller.h"
#include "plant_kernels.h"

static const int measured[FLIGHT_MEASUREMENT] = FLIGHT_MEASURED;
static const int rates[FLIGHT_RATE_COUNT][2] = FLIGHT_RATES; /* (measured real, its rate) */

/* numpy's remainder(a, b) for b > 0: fmod, moved into [0, b), +0 for an exact multiple. */
static double remainder_positive(double a, double b) {
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if (mod < 0.0) {
            mod += b;
        }
    } else {
        mod = 0.0;
    }
    return mod;
}

/* y: the measured reals of the state, sampled `late` s late to first order (late NULL:
 * on time), plus the noise (which holds the link's faults: NaN for a lost packet). */
static void measure(const double *state, const double *noise, const double *late, int wrap,
                    double *y) {
    int i;
    for (i = 0; i < FLIGHT_MEASUREMENT; ++i) {
        y[i] = state[measured[i]];
    }
    if (late != NULL) {
        for (i = 0; i < FLIGHT_RATE_COUNT; ++i) {
            y[rates[i][0]] += state[rates[i][1]] * *late;
        }
    }
    for (i = 0; i < FLIGHT_MEASUREMENT; ++i) {
        y[i] += noise[i];
    }
    if (wrap) {
        double heading = y[FLIGHT_HEADING] + M_PI;
        heading = remainder_positive(heading, 2 * M_PI);
        y[FLIGHT_HEADING] = heading - M_PI;
    }
}

/* (f_v, f_omega) of run `draw` at the integrator's stage times of tick k, into d[stage][3]:
 * bias + scale * amplitude * w(t), w the mean of sin(freq t + phase) over the components,
 * each time and sine computed as sim.disturbance computes them (so the flight is the same
 * to the last bits, not merely to the rounding of the argument, 6e-14 at t = 400 s). */
/* An earlier channel c' < c with a non-zero amplitude and the very same frequencies and
 * phases as channel c (so the very same sines), or -1. */
static int same_waves(const flight_disturbance *dist, size_t draw, int c) {
    const size_t m = (size_t)dist->components;
    int other;
    for (other = 0; other < c; ++other) {
        const size_t a = (draw * 3 + (size_t)other) * m, b = (draw * 3 + (size_t)c) * m;
        if (dist->amplitude[other] != 0.0 &&
            memcmp(dist->freq + a, dist->freq + b, m * sizeof(double)) == 0 &&
            memcmp(dist->phase + a, dist->phase + b, m * sizeof(double)) == 0) {
            return other;
        }
    }
    return -1;
}

static void disturbance_at(const flight_disturbance *dist, size_t draw, size_t k, double h,
                           double *d) {
    const double scale = dist->scale[draw];
    double t[FLIGHT_STAGES];
    int c, j, m;
    for (j = 0; j < FLIGHT_STAGES; ++j) {
        t[j] = (double)k * h + (double)j / (2 * FLIGHT_SUBSTEPS) * h;
    }
    double waves[3][FLIGHT_STAGES];
    for (c = 0; c < 3; ++c) {
        double *wave = waves[c];
        const size_t at = (draw * 3 + (size_t)c) * (size_t)dist->components;
        const int same = same_waves(dist, draw, c);
        for (j = 0; j < FLIGHT_STAGES; ++j) {
            wave[j] = dist->kind == FLIGHT_CONSTANT ? 1.0 : 0.0;
        }
        if (dist->kind == FLIGHT_WAVES && dist->amplitude[c] != 0.0 && same >= 0) {
            memcpy(wave, waves[same], sizeof waves[same]);  /* the same sines, computed once */
        } else if (dist->kind == FLIGHT_WAVES && dist->amplitude[c] != 0.0) {
            for (j = 0; j < FLIGHT_STAGES; ++j) {
                for (m = 0; m < dist->components; ++m) {
                    wave[j] += sin(dist->freq[at + m] * t[j] + dist->phase[at + m]);
                }
                wave[j] /= (double)dist->components;
            }
        }
        for (j = 0; j < FLIGHT_STAGES; ++j) {
            d[3 * j + c] = dist->bias[c] + scale * (dist->amplitude[c] * wave[j]);
        }
    }
}

/* The actuators moved towards the command by lag[c] (1: the command itself, to the bit). */
static const double *lagged(const double *lag, double *actuators, const double *command) {
    int c;
    if (lag == NULL) {
        return command;
    }
    for (c = 0; c < FLIGHT_COMMAND; ++c) {
        actuators[c] = lag[c] == 1.0 ? command[c]
                                     : actuators[c] + lag[c] * (command[c] - actuators[c]);
    }
    return actuators;
}

static void plant_step_held(const double *x, const double *u, const double *theta,
                            const double *d, double *next) {
    const double *arg[4];
    double *res[1];
    arg[0] = x;
    arg[1] = u;
    arg[2] = theta;
    arg[3] = d;
    res[0] = next;
    plant_step(arg, res, NULL, NULL, 0);
}

/* Run i of the batch over ticks start .. stop-1; `shared`, if not NULL, holds the
 * disturbance of every tick (the same for all runs). */
static void fly_run(const flight_batch *b, size_t i, size_t start, size_t stop,
                    const double *shared) {
    const size_t n = b->runs;
    size_t k;
    {
        const double *theta = b->theta + 2 * i;
        const double *params = b->params + FLIGHT_PARAMS * i;
        const size_t draw = b->disturbance.draws == 1 ? 0 : i;
        for (k = start; k < stop; ++k) {
            const size_t row = k * n + i;
            const size_t seen = (k > b->delay ? k - b->delay : 0) * n + i;
            const size_t sample = (k - start) * b->noise_runs + (b->noise_runs == 1 ? 0 : i);
            const double *noise = b->noise + sample * FLIGHT_MEASUREMENT;
            const double *late = b->late != NULL ? b->late + sample : NULL;
            double y[FLIGHT_MEASUREMENT], own[3 * FLIGHT_STAGES];
            const double *d = own;
            double *estimate = b->estimates + (row + n) * FLIGHT_OBSERVER;
            double *command = b->commands + row * FLIGHT_COMMAND;
            measure(b->states + seen * FLIGHT_PLANT, noise, late, b->wrap_heading, y);
            if (b->measured != NULL) {
                memcpy(b->measured + row * FLIGHT_MEASUREMENT, y, sizeof y);
            }
            memcpy(estimate, estimate - n * FLIGHT_OBSERVER, FLIGHT_OBSERVER * sizeof(double));
            b->statuses[row] = (double)flight_controller_step(params, estimate, y,
                                                              b->reference + k * FLIGHT_REFERENCE,
                                                              command);
            if (shared != NULL) {
                d = shared + (k - start) * 3 * FLIGHT_STAGES;
            } else {
                disturbance_at(&b->disturbance, draw, k, b->period, own);
            }
            plant_step_held(b->states + row * FLIGHT_PLANT,
                            lagged(b->lag, b->actuators + i * FLIGHT_COMMAND, command), theta, d,
                            b->states + (row + n) * FLIGHT_PLANT);
        }
    }
}

int flight_fly(const flight_batch *b, size_t start, size_t stop) {
    /* Runs that all see one disturbance share it: computed once per tick, not once per run. */
    double *shared = NULL;
    long i;
    if (b->disturbance.draws == 1 && b->runs > 1 && stop > start) {
        shared = malloc((stop - start) * 3 * FLIGHT_STAGES * sizeof(double));
        if (shared == NULL) {
            return -1;
        }
#ifdef _OPENMP
#pragma omp parallel for num_threads(b->threads) schedule(static)
#endif
        for (i = 0; i < (long)(stop - start); ++i) {
            disturbance_at(&b->disturbance, 0, start + (size_t)i, b->period,
                           shared + (size_t)i * 3 * FLIGHT_STAGES);
        }
    }
#ifdef _OPENMP
#pragma omp parallel for num_threads(b->threads) schedule(static)
#endif
    for (i = 0; i < (long)b->runs; ++i) {
        fly_run(b, (size_t)i, start, stop, shared);
    }
    free(shared);
    return 0;
}

void flight_errors(size_t rows, size_t runs, const double *states, const double *estimates,
                   const double *reference, const double *gains, size_t gain_runs,
                   double *out, int threads) {
    const size_t plane = rows * runs;
    long at;
#ifdef _OPENMP
#pragma omp parallel for num_threads(threads) schedule(static)
#endif
    for (at = 0; at < (long)plane; ++at) {
        const size_t row = (size_t)at;
        const double *x = states + row * FLIGHT_PLANT, *e = estimates + row * FLIGHT_OBSERVER;
        const double *arg[4];
        double z[5], *res[1];
        arg[0] = x;
        arg[1] = e;
        arg[2] = reference + (row / runs) * FLIGHT_REFERENCE;
        arg[3] = gains + (gain_runs == 1 ? 0 : row % runs) * 4;
        res[0] = z;
        tracking_errors(arg, res, NULL, NULL, 0);
        out[row] = hypot(z[0], z[1]);
        out[plane + row] = hypot(z[2], z[3]);
        out[2 * plane + row] = fabs(z[4]);
        out[3 * plane + row] = hypot(e[2] - x[2], e[3] - x[3]);
    }
}
