/* The C flight loop of the simulation (flight.c): a batch of runs over a range of ticks. */
#ifndef FLIGHT_H
#define FLIGHT_H

#include <stddef.h>

#include "flight_config.h"

#define FLIGHT_STAGES (2 * FLIGHT_SUBSTEPS + 1) /* stage times of RK4 over one period */
#define FLIGHT_NONE 0
#define FLIGHT_CONSTANT 1
#define FLIGHT_WAVES 2

/* The scenario's disturbance: bias + scale * amplitude * w(t), w = 0 (none), 1 (constant) or
 * the mean of `components` sinusoids sin(freq t + phase) per channel (sinusoidal, random). */
typedef struct {
    int kind;
    int components;
    size_t draws;             /* 1 (every run alike) or the number of runs */
    const double *bias;       /* [3] */
    const double *amplitude;  /* [3] */
    const double *scale;      /* [draws] */
    const double *phase;      /* [draws][3][components] */
    const double *freq;       /* [draws][3][components], rad/s */
} flight_disturbance;

/* Recorded tick-major: states[K+1][runs][PLANT], estimates[K+1][runs][OBSERVER],
 * commands[K][runs][COMMAND], statuses[K][runs]; row 0 of states and estimates is set. */
typedef struct {
    size_t runs;
    int threads;              /* runs are spread over this many threads (OpenMP) */
    double period;
    size_t delay;             /* samples of measurement delay */
    int wrap_heading;         /* report psi in [-pi, pi) */
    double *states;
    double *estimates;
    double *commands;
    double *statuses;
    const double *reference;  /* [K+1][REFERENCE], shared by the runs */
    const double *theta;      /* [runs][2]: the plant's m, J */
    const double *params;     /* [runs][FLIGHT_PARAMS]: the controller's, if any */
    const double *noise;      /* [stop - start][noise_runs][MEASUREMENT], added to y */
    size_t noise_runs;        /* 1 (the same noise for every run) or runs */
    const double *late;       /* [stop - start][noise_runs] s each sample is late, or NULL */
    const double *lag;        /* [COMMAND] the actuators' step fraction (1: none), or NULL */
    double *actuators;        /* [runs][COMMAND] what the lagging actuators give */
    double *measured;         /* [K][runs][MEASUREMENT] the controller's input, or NULL */
    flight_disturbance disturbance;
} flight_batch;

/* Fly ticks start .. stop-1 of every run of the batch; -1 if memory ran out. */
int flight_fly(const flight_batch *batch, size_t start, size_t stop);

/* The tracking errors of rows x runs recorded ticks (states, estimates as above, reference
 * [rows][REFERENCE], gains [gain_runs][4] = k1, k2, delta): out[4][rows][runs] holds
 * |z1|, |z2|, |z3| and |v_hat - v|. */
void flight_errors(size_t rows, size_t runs, const double *states, const double *estimates,
                   const double *reference, const double *gains, size_t gain_runs,
                   double *out, int threads);

#endif /* FLIGHT_H */
