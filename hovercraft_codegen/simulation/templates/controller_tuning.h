/* The controller of the C flight loop: the tuning step, the candidate's gains as inputs
 * (tuning_kernels.h, CasADi's code of the step with k1, k2, k3 and L as arguments). The
 * estimates are replaced and the saturation flags set by comparison, as the mapped kernel does. */
#include <string.h>

#include "tuning_kernels.h"

static int flight_controller_step(const double *params, double *estimate, const double *y,
                                  const double *reference, double *command) {
    double raw[FLIGHT_COMMAND], next[FLIGHT_ESTIMATE];
    const double *arg[4];
    double *res[3];
    arg[0] = y;
    arg[1] = estimate;
    arg[2] = reference;
    arg[3] = params;
    res[0] = raw;
    res[1] = command;
    res[2] = next;
    tuning_step(arg, res, NULL, NULL, 0);
    memcpy(estimate, next, sizeof next);
    return {% for flag in saturation %}(raw[{{ flag.index }}] != command[{{ flag.index }}] ? {{ flag.bit }} : 0){{ " |\n           " if not loop.last else "" }}{% endfor %};
}
