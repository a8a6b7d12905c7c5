/* The controller of the C flight loop: the generated step of the design ({{ prefix }}.h). */
#include "{{ prefix }}.h"

static int flight_controller_step(const double *params, double *estimate, const double *y,
                                  const double *reference, double *command) {
    (void)params;
    return {{ prefix }}_step(({{ prefix }}_observer *)estimate, (const {{ prefix }}_measurement *)y,
                          (const {{ prefix }}_reference *)reference, ({{ prefix }}_command *)command);
}
