/*
 * SpringDamperC: a mass-spring-damper as an FMI 2.0 co-simulation FMU in C.
 *
 *     m x'' + c x' + k x = force
 *
 * Input `force` (N); outputs `x` (m) and `v` (m/s), the Integer
 * `crossings` (how many times x has changed sign), the Boolean
 * `moving_right` (v > 0) and the String `direction` ("right", "left" or
 * "at rest", the sign of v); parameters `mass_kg`,
 * `stiffness_n_per_m`, `damping_ns_per_m` and the initial position `x0_m`
 * (the mass starts at rest). Each fmi2DoStep(t, h) takes one semi-implicit
 * (symplectic) Euler step of size h with the force held over it:
 *
 *     v += h (force - c v - k x) / m;   x += h v
 *
 * The FMU can end the simulation itself, as models with a stop time of
 * their own do: the step that reaches parameter `end_time_s` (default
 * 1e300 s, never) goes only as far as that time and returns fmi2Discard;
 * fmi2GetRealStatus(fmi2LastSuccessfulTime) is then `end_time_s` and
 * fmi2GetBooleanStatus(fmi2Terminated) is the Boolean parameter
 * `ends_simulation` (default true; false makes the discard one that a host
 * would have to retry).
 *
 * Written like a third-party FMU, for measuring what a host spends on a
 * communication step when the model itself costs next to nothing. The
 * variables and their value references are those of modelDescription.xml
 * next to this file; build both into an FMU with bench/build_c_fmu.py.
 *
 * What is supported: co-simulation, any number of instances per process,
 * Real get/set, Integer get, Boolean get/set, fmi2Reset, variable communication step
 * sizes, the status queries fmi2LastSuccessfulTime and fmi2Terminated
 * after a discarded step. Every other optional capability (FMU state,
 * directional derivatives, input interpolation, output derivatives,
 * asynchronous steps, the other status queries) is declared absent in the
 * model description, and its function logs an error and returns fmi2Error. Errors are always logged, through the
 * environment's logger with category "logStatusError", whatever loggingOn
 * says: this FMU has no debug messages for it to switch.
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* Must equal the guid of modelDescription.xml. */
#define GUID "{5b3c2f0e-8d7a-4e61-9c2b-1f4a6d8e0c37}"

/* Value references, as in modelDescription.xml. */
enum {
    VR_FORCE,
    VR_X,
    VR_V,
    VR_MASS,
    VR_STIFFNESS,
    VR_DAMPING,
    VR_X0,
    VR_END_TIME,
    N_VARIABLES
};

/* The value references of the Integer variable and of the Boolean ones. */
#define VR_CROSSINGS 0
#define VR_ENDS_SIMULATION 0
#define VR_MOVING_RIGHT 1
#define VR_DIRECTION 0

/* The start values, by value reference. */
static const fmi2Real START[N_VARIABLES] = {
    [VR_FORCE] = 0.0,
    [VR_X] = 0.0,
    [VR_V] = 0.0,
    [VR_MASS] = 1.0,
    [VR_STIFFNESS] = 100.0,
    [VR_DAMPING] = 2.0,
    [VR_X0] = 0.0,
    [VR_END_TIME] = 1e300,
};

/* The variables' names, by value reference, for messages. */
static const char *const NAMES[N_VARIABLES] = {
    [VR_FORCE] = "force",
    [VR_X] = "x",
    [VR_V] = "v",
    [VR_MASS] = "mass_kg",
    [VR_STIFFNESS] = "stiffness_n_per_m",
    [VR_DAMPING] = "damping_ns_per_m",
    [VR_X0] = "x0_m",
    [VR_END_TIME] = "end_time_s",
};

/* The states of the FMI 2.0 co-simulation state machine that matter here,
 * as bits so that a function can name the set it is allowed in. */
typedef enum {
    MODE_INSTANTIATED = 1 << 0,
    MODE_INITIALIZATION = 1 << 1,
    MODE_STEP_COMPLETE = 1 << 2,
    MODE_TERMINATED = 1 << 3,
    MODE_ERROR = 1 << 4,
    MODE_STEP_FAILED = 1 << 5
} Mode;

typedef struct {
    fmi2Real values[N_VARIABLES];
    fmi2Boolean ends_simulation;
    fmi2Integer crossings;
    fmi2Real last_successful_time;
    Mode mode;
    char *name;
    fmi2CallbackFunctions functions; /* a copy: the host's need not outlive fmi2Instantiate */
} Instance;

/* Logs an error of instance `inst` with a printf-style format. */
#define LOG_ERROR(inst, ...)                                                  \
    (inst)->functions.logger((inst)->functions.componentEnvironment,          \
                             (inst)->name, fmi2Error, "logStatusError",       \
                             __VA_ARGS__)

/* The state machine's name of a mode, for messages. */
static const char *mode_name(Mode mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initializationMode";
    case MODE_STEP_COMPLETE: return "stepComplete";
    case MODE_TERMINATED: return "terminated";
    case MODE_STEP_FAILED: return "stepFailed";
    default: return "error";
    }
}

/* Returns whether `inst` is in one of `modes`; logs an error if not. */
static int allowed(Instance *inst, const char *function, unsigned modes) {
    if (inst->mode & modes) {
        return 1;
    }
    LOG_ERROR(inst, "%s is not allowed in state %s", function, mode_name(inst->mode));
    return 0;
}

/* Puts `inst` into the error mode and returns fmi2Error. */
static fmi2Status fail(Instance *inst) {
    inst->mode = MODE_ERROR;
    return fmi2Error;
}

/* x and v at the start time, from the parameters. */
static void initial_state(Instance *inst) {
    inst->values[VR_X] = inst->values[VR_X0];
    inst->values[VR_V] = 0.0;
    inst->crossings = 0;
}

/* Checks the parameters before the first step; logs what is wrong. */
static int parameters_valid(Instance *inst) {
    const fmi2Real *p = inst->values;
    if (!(p[VR_MASS] > 0.0 && isfinite(p[VR_MASS]))) {
        LOG_ERROR(inst, "mass_kg = %g: must be positive and finite", p[VR_MASS]);
        return 0;
    }
    if (!(p[VR_STIFFNESS] >= 0.0 && isfinite(p[VR_STIFFNESS]))) {
        LOG_ERROR(inst, "stiffness_n_per_m = %g: must be >= 0 and finite", p[VR_STIFFNESS]);
        return 0;
    }
    if (!(p[VR_DAMPING] >= 0.0 && isfinite(p[VR_DAMPING]))) {
        LOG_ERROR(inst, "damping_ns_per_m = %g: must be >= 0 and finite", p[VR_DAMPING]);
        return 0;
    }
    if (!isfinite(p[VR_X0])) {
        LOG_ERROR(inst, "x0_m = %g: must be finite", p[VR_X0]);
        return 0;
    }
    if (!(p[VR_END_TIME] > 0.0)) {
        LOG_ERROR(inst, "end_time_s = %g: must be positive", p[VR_END_TIME]);
        return 0;
    }
    return 1;
}

/* Appends a line to the file $SPRING_DAMPER_INSTANTIATIONS names, if it is
 * set: how a test counts the instances its host makes. */
static void count_instantiation(void) {
    const char *path = getenv("SPRING_DAMPER_INSTANTIATIONS");
    FILE *file = path ? fopen(path, "a") : NULL;
    if (file) {
        fputs("instantiated\n", file);
        fclose(file);
    }
}

/* Logs that `function` is not supported and returns fmi2Error. */
static fmi2Status unsupported(fmi2Component c, const char *function) {
    LOG_ERROR((Instance *)c, "%s is not supported by this FMU", function);
    return fmi2Error;
}

/* Get/set of a type this FMU has no variables of: nothing to do for no
 * value references, else an error naming the first. */
static fmi2Status no_variables(fmi2Component c, const char *function,
                               const fmi2ValueReference vr[], size_t nvr) {
    if (nvr == 0) {
        return fmi2OK;
    }
    LOG_ERROR((Instance *)c, "%s: no variable has value reference %u", function, vr[0]);
    return fmi2Error;
}

/* ---- Common functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[]) {
    (void)loggingOn; /* errors are logged regardless (see the top) */
    for (size_t i = 0; i < nCategories; i++) {
        if (strcmp(categories[i], "logStatusError") != 0) {
            LOG_ERROR((Instance *)c, "fmi2SetDebugLogging: unknown log category \"%s\"",
                      categories[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                              fmi2String fmuGUID, fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation, (void)visible, (void)loggingOn;
    if (!functions || !functions->logger || !functions->allocateMemory || !functions->freeMemory) {
        return NULL;
    }
    /* Until the instance exists, errors are logged under the name given. */
    Instance early = {.name = (char *)instanceName, .functions = *functions};
    if (!instanceName || !*instanceName) {
        LOG_ERROR(&early, "fmi2Instantiate: the instance name is empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(&early, "fmi2Instantiate: this FMU supports co-simulation only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        LOG_ERROR(&early, "fmi2Instantiate: GUID %s does not match this binary's %s",
                  fmuGUID ? fmuGUID : "(null)", GUID);
        return NULL;
    }
    Instance *inst = functions->allocateMemory(1, sizeof(Instance));
    char *name = functions->allocateMemory(strlen(instanceName) + 1, 1);
    if (!inst || !name) {
        LOG_ERROR(&early, "fmi2Instantiate: out of memory");
        if (inst) {
            functions->freeMemory(inst);
        }
        if (name) {
            functions->freeMemory(name);
        }
        return NULL;
    }
    strcpy(name, instanceName);
    memcpy(inst->values, START, sizeof START);
    inst->ends_simulation = fmi2True;
    inst->mode = MODE_INSTANTIATED;
    inst->name = name;
    inst->functions = *functions;
    count_instantiation();
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (!inst) {
        return;
    }
    fmi2CallbackFreeMemory free_memory = inst->functions.freeMemory;
    free_memory(inst->name);
    free_memory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)startTime;
    (void)stopTimeDefined, (void)stopTime;
    return allowed(c, "fmi2SetupExperiment", MODE_INSTANTIATED) ? fmi2OK : fail(c);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) {
        return fail(inst);
    }
    inst->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2ExitInitializationMode", MODE_INITIALIZATION) ||
        !parameters_valid(inst)) {
        return fail(inst);
    }
    initial_state(inst);
    inst->mode = MODE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2Terminate", MODE_STEP_COMPLETE | MODE_STEP_FAILED)) {
        return fail(inst);
    }
    inst->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    memcpy(inst->values, START, sizeof START);
    inst->ends_simulation = fmi2True;
    inst->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

/* ---- Getting and setting values ---- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2GetReal",
                 MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED |
                     MODE_ERROR)) {
        return fail(inst);
    }
    if (inst->mode == MODE_INITIALIZATION) {
        initial_state(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARIABLES) {
            LOG_ERROR(inst, "fmi2GetReal: no Real variable has value reference %u", vr[i]);
            return fail(inst);
        }
        value[i] = inst->values[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2SetReal",
                 MODE_INSTANTIATED | MODE_INITIALIZATION | MODE_STEP_COMPLETE)) {
        return fail(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_FORCE:
            break;
        case VR_MASS:
        case VR_STIFFNESS:
        case VR_DAMPING:
        case VR_X0:
        case VR_END_TIME:
            if (inst->mode == MODE_STEP_COMPLETE) {
                LOG_ERROR(inst, "fmi2SetReal: parameter %s is fixed after initialization",
                          NAMES[vr[i]]);
                return fail(inst);
            }
            break;
        case VR_X:
        case VR_V:
            LOG_ERROR(inst, "fmi2SetReal: output %s is calculated, it cannot be set",
                      NAMES[vr[i]]);
            return fail(inst);
        default:
            LOG_ERROR(inst, "fmi2SetReal: no Real variable has value reference %u", vr[i]);
            return fail(inst);
        }
        inst->values[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2GetInteger",
                 MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED |
                     MODE_ERROR)) {
        return fail(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_CROSSINGS) {
            LOG_ERROR(inst, "fmi2GetInteger: no Integer variable has value reference %u", vr[i]);
            return fail(inst);
        }
        value[i] = inst->crossings;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2GetBoolean",
                 MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED |
                     MODE_ERROR)) {
        return fail(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_ENDS_SIMULATION:
            value[i] = inst->ends_simulation;
            break;
        case VR_MOVING_RIGHT:
            value[i] = inst->values[VR_V] > 0.0 ? fmi2True : fmi2False;
            break;
        default:
            LOG_ERROR(inst, "fmi2GetBoolean: no Boolean variable has value reference %u", vr[i]);
            return fail(inst);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2GetString",
                 MODE_INITIALIZATION | MODE_STEP_COMPLETE | MODE_STEP_FAILED | MODE_TERMINATED |
                     MODE_ERROR)) {
        return fail(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_DIRECTION) {
            LOG_ERROR(inst, "fmi2GetString: no String variable has value reference %u", vr[i]);
            return fail(inst);
        }
        const fmi2Real v = inst->values[VR_V];
        value[i] = v > 0.0 ? "right" : v < 0.0 ? "left" : "at rest";
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)value;
    return no_variables(c, "fmi2SetInteger", vr, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *inst = c;
    if (!allowed(inst, "fmi2SetBoolean", MODE_INSTANTIATED | MODE_INITIALIZATION)) {
        return fail(inst);
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_ENDS_SIMULATION) {
            LOG_ERROR(inst, "fmi2SetBoolean: no Boolean variable has value reference %u", vr[i]);
            return fail(inst);
        }
        inst->ends_simulation = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)value;
    return no_variables(c, "fmi2SetString", vr, nvr);
}

/* ---- FMU state (canGetAndSetFMUstate = false) ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate, (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    (void)FMUstate, (void)serializedState, (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    (void)serializedState, (void)size, (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

/* ---- Directional derivatives (providesDirectionalDerivative = false) ---- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown;
    (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- Co-simulation ---- */

/* canInterpolateInputs = false */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

/* maxOutputDerivativeOrder = 0 */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = c;
    fmi2Real t = currentCommunicationPoint, h = communicationStepSize;
    if (!allowed(inst, "fmi2DoStep", MODE_STEP_COMPLETE)) {
        return fail(inst);
    }
    if (!(h > 0.0)) {
        LOG_ERROR(inst, "fmi2DoStep at t = %g s: the step size %g s is not positive", t, h);
        return fail(inst);
    }
    fmi2Real *r = inst->values;
    /* The step that reaches the end time (to within a billionth of it)
     * stops there. */
    int ends = t + h >= r[VR_END_TIME] - 1e-9 * h;
    fmi2Real step = ends ? r[VR_END_TIME] - t : h;
    if (step > 0.0) {
        fmi2Real before = r[VR_X];
        fmi2Real a =
            (r[VR_FORCE] - r[VR_DAMPING] * r[VR_V] - r[VR_STIFFNESS] * r[VR_X]) / r[VR_MASS];
        r[VR_V] += step * a;
        r[VR_X] += step * r[VR_V];
        if ((before < 0.0 && r[VR_X] >= 0.0) || (before > 0.0 && r[VR_X] <= 0.0)) {
            inst->crossings++;
        }
    }
    if (!isfinite(r[VR_X]) || !isfinite(r[VR_V])) {
        LOG_ERROR(inst, "fmi2DoStep at t = %g s: the state is not finite (x = %g m, v = %g m/s)",
                  t, r[VR_X], r[VR_V]);
        return fail(inst);
    }
    if (ends) {
        inst->last_successful_time = r[VR_END_TIME];
        inst->mode = MODE_STEP_FAILED;
        return fmi2Discard;
    }
    return fmi2OK;
}

/* canRunAsynchronuously = false: no step is ever pending or cancelable. */
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = c;
    if (s != fmi2LastSuccessfulTime) {
        return unsupported(c, "fmi2GetRealStatus of a kind other than fmi2LastSuccessfulTime");
    }
    if (!allowed(inst, "fmi2GetRealStatus", MODE_STEP_FAILED)) {
        return fail(inst);
    }
    *value = inst->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = c;
    if (s != fmi2Terminated) {
        return unsupported(c, "fmi2GetBooleanStatus of a kind other than fmi2Terminated");
    }
    if (!allowed(inst, "fmi2GetBooleanStatus", MODE_STEP_FAILED)) {
        return fail(inst);
    }
    *value = inst->ends_simulation;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
