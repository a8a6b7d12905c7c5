/* FMI 2.0 co-simulation wrapper of the generated controller (hovercraft.h), design sha256 {{ digest }}.
 *
 * Semantics: the reference is the design's, at the FMU's own time t_k = startTime + k / rate.
 * Outputs depend directly on the inputs: after the inputs (p, psi, omega) at t_k are set, T, tau
 * and status are the saturated command hovercraft_step issues from the current estimate, and
 * fmi2DoStep(t_k, 1/rate) commits the observer update made with that command. The observer is
 * initialised (hovercraft_init) from the first measurement of the first step. The integer
 * input `valid` (1 at start) says whether the measurement arrived: 0 steps without one (the
 * controller coasts, then gives the safe command), as does a non-finite measurement; before
 * the observer holds an estimate, such a step gives the safe command and commits nothing.
 * The outputs keep the last command until new inputs are set. A communication step of n/rate
 * (n a whole number) runs n ticks of the controller with the inputs held over the step, as FMI
 * holds them: the first with the command set out at t_k, each later one issuing its command
 * from the same inputs at its own tick, so the outputs after the step are the last tick's
 * command. Any other step size is refused.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hovercraft.h"

#define GUID "{{ guid }}"
#define PERIOD (1.0 / HOVERCRAFT_RATE_HZ)
{% for name, ref in value_references %}
#define VR_{{ name|upper }} {{ ref }}
{% endfor %}

typedef enum { INSTANTIATED, INITIALISING, STEPPING, TERMINATED } Phase;

/* Everything that fmi2GetFMUstate saves. */
typedef struct {
    Phase phase;
    double start_time;
    unsigned long tick;             /* time = start_time + tick * PERIOD */
    int initialised;                /* the observer holds an estimate */
    int dirty;                      /* inputs set since the command was computed */
    int estimating;                 /* `next` holds an estimate to commit */
    fmi2Integer valid;              /* the measurement arrived (input) */
    hovercraft_measurement y;
    hovercraft_observer observer;   /* the estimate at the current tick */
    hovercraft_observer next;       /* after the update with the issued command */
    hovercraft_command command;
    hovercraft_status status;
} State;

typedef struct {
    fmi2CallbackFunctions functions;
    fmi2String name;
    int logging;
    State s;
} Instance;

static void say(Instance *fmu, fmi2Status status, const char *category, const char *message) {
    if (fmu->functions.logger != NULL && (fmu->logging || status >= fmi2Error)) {
        fmu->functions.logger(fmu->functions.componentEnvironment, fmu->name, status, category,
                              "%s", message);
    }
}

static fmi2Status fail(Instance *fmu, const char *message) {
    say(fmu, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

static double now(const State *s) { return s->start_time + (double)s->tick * PERIOD; }

/* The command from the current estimate and inputs, and the update it leads to; without
 * an estimate yet and no measurement to start one, the safe command {clip(0), 0}. */
static void issue(State *s) {
    hovercraft_reference ref;
    const hovercraft_measurement *y = s->valid ? &s->y : NULL;
    hovercraft_reference_at(now(s), &ref, NULL);
    s->next = s->observer;
    s->estimating = s->initialised || (y != NULL && hovercraft_init(&s->next, y) == HOVERCRAFT_OK);
    if (s->estimating) {
        s->status = hovercraft_step(&s->next, y, &ref, &s->command);
    } else {
        s->command.thrust = 0.0 < HOVERCRAFT_THRUST_MIN ? HOVERCRAFT_THRUST_MIN
                            : (0.0 > HOVERCRAFT_THRUST_MAX ? HOVERCRAFT_THRUST_MAX : 0.0);
        s->command.torque = 0.0;
        s->status = HOVERCRAFT_INVALID_INPUT;
    }
    s->dirty = 0;
}

static void fresh(State *s) {
    memset(s, 0, sizeof *s);
    s->phase = INSTANTIATED;
    s->dirty = 1;
    s->valid = 1;
}

/* --- common functions ------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *fmu;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL
        || instanceName == NULL || fmuType != fmi2CoSimulation || fmuGUID == NULL
        || strcmp(fmuGUID, GUID) != 0) {
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s", fmuType != fmi2CoSimulation
                              ? "only co-simulation is provided" : "wrong GUID or no callbacks");
        }
        return NULL;
    }
    fmu = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (fmu == NULL) return NULL;
    fmu->functions = *functions;
    fmu->name = instanceName;
    fmu->logging = loggingOn;
    fresh(&fmu->s);
    return fmu;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *fmu = (Instance *)c;
    if (fmu != NULL) fmu->functions.freeMemory(fmu);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *fmu = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (fmu->s.phase != INSTANTIATED) return fail(fmu, "fmi2SetupExperiment after initialisation");
    if (!isfinite(startTime)) return fail(fmu, "startTime must be finite");
    fmu->s.start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *fmu = (Instance *)c;
    if (fmu->s.phase != INSTANTIATED) return fail(fmu, "already initialised");
    fmu->s.phase = INITIALISING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *fmu = (Instance *)c;
    if (fmu->s.phase != INITIALISING) return fail(fmu, "not in initialisation mode");
    fmu->s.phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Instance *)c)->s.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fresh(&((Instance *)c)->s);
    return fmi2OK;
}

/* --- variables ---------------------------------------------------------------- */

static double *input(State *s, fmi2ValueReference vr) {
    switch (vr) {
{% for name, lvalue in inputs %}
    case VR_{{ name|upper }}: return &s->y.{{ lvalue }};
{% endfor %}
    default: return NULL;
    }
}

static int real(State *s, fmi2ValueReference vr, double *value) {
    const double *in = input(s, vr);
    hovercraft_reference ref;
    if (in != NULL) { *value = *in; return 1; }
    switch (vr) {
{% for name, lvalue in outputs %}
    case VR_{{ name|upper }}:
        if (s->dirty) issue(s);
        *value = s->command.{{ lvalue }};
        return 1;
{% endfor %}
{% for name, lvalue in estimates %}
    case VR_{{ name|upper }}: *value = s->observer.{{ lvalue }}; return 1;
{% endfor %}
{% for name, lvalue in reference %}
    case VR_{{ name|upper }}:
        hovercraft_reference_at(now(s), &ref, NULL);
        *value = ref.{{ lvalue }};
        return 1;
{% endfor %}
    default: return 0;
    }
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *fmu = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (!real(&fmu->s, vr[i], &value[i])) return fail(fmu, "fmi2GetReal: unknown value reference");
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *fmu = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        double *in = input(&fmu->s, vr[i]);
        if (in == NULL) return fail(fmu, "fmi2SetReal: only {{ inputs|map('first')|join(', ') }} can be set");
        *in = value[i];
    }
    fmu->s.dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *fmu = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (vr[i] == VR_VALID) {
            value[i] = fmu->s.valid;
            continue;
        }
        if (vr[i] != VR_STATUS) return fail(fmu, "fmi2GetInteger: unknown value reference");
        if (fmu->s.dirty) issue(&fmu->s);
        value[i] = fmu->s.status;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *fmu = (Instance *)c;
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_VALID || (value[i] != 0 && value[i] != 1)) {
            return fail(fmu, "fmi2SetInteger: only valid can be set, to 0 or 1");
        }
        fmu->s.valid = value[i];
    }
    fmu->s.dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2GetBoolean: no boolean variables");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2SetBoolean: no boolean variables");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2GetString: no string variables");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "fmi2SetString: no string variables");
}

/* --- FMU state: a copy of State --------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *fmu = (Instance *)c;
    if (*FMUstate == NULL) *FMUstate = fmu->functions.allocateMemory(1, sizeof(State));
    if (*FMUstate == NULL) return fail(fmu, "fmi2GetFMUstate: out of memory");
    memcpy(*FMUstate, &fmu->s, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *fmu = (Instance *)c;
    if (FMUstate == NULL) return fail(fmu, "fmi2SetFMUstate: no state");
    memcpy(&fmu->s, FMUstate, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (FMUstate != NULL && *FMUstate != NULL) {
        ((Instance *)c)->functions.freeMemory(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    (void)size;
    return fail((Instance *)c, "serialisation of the FMU state is not provided");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return fail((Instance *)c, "serialisation of the FMU state is not provided");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return fail((Instance *)c, "serialisation of the FMU state is not provided");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return fail((Instance *)c, "directional derivatives are not provided");
}

/* --- co-simulation ------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "input derivatives are not used");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)order;
    (void)value;
    return nvr == 0 ? fmi2OK : fail((Instance *)c, "output derivatives are not provided");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *fmu = (Instance *)c;
    State *s = &fmu->s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s->phase != STEPPING) return fail(fmu, "fmi2DoStep outside step mode");
    double ticks = communicationStepSize / PERIOD;
    double whole = floor(ticks + 0.5);
    if (!(whole >= 1.0 && whole <= 1e9 && fabs(ticks - whole) <= 1e-9 * whole)) {
        return fail(fmu, "the communication step size must be a whole multiple of 1/rate = "
                    {{ period_text }} " s (that many ticks of the controller)");
    }
    if (fabs(currentCommunicationPoint - now(s)) > 1e-6 * PERIOD) {
        return fail(fmu, "fmi2DoStep: currentCommunicationPoint is not the FMU's time");
    }
    if (s->dirty) issue(s);
    for (unsigned long k = 0; k < (unsigned long)whole; k++) {
        if (k > 0) issue(s);  /* an inner tick: the inputs held, as FMI holds them */
        if (s->estimating) {
            s->observer = s->next;
            s->initialised = 1;
        }
        s->tick++;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return fail((Instance *)c, "fmi2CancelStep: steps are never asynchronous");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    return fail((Instance *)c, "fmi2GetStatus: steps are never asynchronous");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *fmu = (Instance *)c;
    if (s != fmi2LastSuccessfulTime) return fail(fmu, "fmi2GetRealStatus: unknown kind");
    *value = now(&fmu->s);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    return fail((Instance *)c, "fmi2GetIntegerStatus: no integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *fmu = (Instance *)c;
    if (s != fmi2Terminated) return fail(fmu, "fmi2GetBooleanStatus: unknown kind");
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    return fail((Instance *)c, "fmi2GetStringStatus: no string status");
}
