/*
 * SpringDamper3: the mass-spring-damper of bench/c_fmu as an FMI 3.0
 * co-simulation FMU in C, with a variable of most of FMI 3.0's types.
 *
 *     m x'' + c x' + k x = force
 *
 * Inputs `force` (Float64, N) and `force_parts`, a Float64 array of 2
 * values added to it (N). Outputs: `x` (m) and `v` (m/s) as Float64;
 * `state`, a Float32 array of 2 values (x, v); `crossings`, a UInt16
 * (how many times x has changed sign); `steps`, an Int64 (doSteps taken);
 * `moving_right`, a Boolean (v > 0); `sign`, an Enumeration of type
 * Direction (-1, 0, 1: the sign of v); `direction`, a String (`label`
 * and "right", "left" or "at rest"). Parameters: `mass_kg`,
 * `stiffness_n_per_m`, `damping_ns_per_m`, `x0_m` (the mass starts at
 * rest there), `end_time_s` (Float64); `substeps` (Int8, the Euler steps
 * each doStep takes); `label` (String).
 *
 * Each fmi3DoStep(t, h) takes `substeps` semi-implicit (symplectic) Euler
 * steps of h / substeps with the force held:
 *
 *     v += dt (f - c v - k x) / m;   x += dt v,   f = force + force_parts[0] + force_parts[1]
 *
 * The FMU ends the simulation itself once it reaches `end_time_s`
 * (default 1e300 s, never): the step that reaches it goes only as far,
 * and returns fmi3OK with terminateSimulation set and lastSuccessfulTime
 * that time.
 *
 * What is supported: co-simulation without event mode, early return or
 * intermediate updates; get and set of the types above; fmi3Reset. Every
 * other function is defined (fmpy binds them all) and logs an error and
 * returns fmi3Error. Errors are always logged, with category
 * "logStatusError". Build it with `bench/build_c_fmu.py --fmu SpringDamper3`.
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

/* Must equal the instantiationToken of modelDescription.xml. */
#define TOKEN "{0f7d2c61-3a9e-4b58-8e21-6c4d9a0b7e53}"

/* Value references, as in modelDescription.xml. */
enum {
    VR_TIME,
    VR_FORCE,
    VR_X,
    VR_V,
    VR_STATE,
    VR_CROSSINGS,
    VR_STEPS,
    VR_MOVING_RIGHT,
    VR_SIGN,
    VR_DIRECTION,
    VR_MASS,
    VR_STIFFNESS,
    VR_DAMPING,
    VR_X0,
    VR_END_TIME,
    VR_SUBSTEPS,
    VR_LABEL,
    VR_FORCE_PARTS,
};

#define LABEL_BYTES 64

typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Mode;

typedef struct {
    char *name;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    Mode mode;
    double time, force, force_parts[2], x, v;
    double mass, stiffness, damping, x0, end_time;
    int8_t substeps;
    uint16_t crossings;
    int64_t steps;
    char label[LABEL_BYTES];
    char direction[LABEL_BYTES + 16];
} Instance;

static void log_error(Instance *m, const char *function, const char *message) {
    if (m->log) {
        char text[256];
        snprintf(text, sizeof text, "%s: %s", function, message);
        m->log(m->environment, fmi3Error, "logStatusError", text);
    }
}

static void set_defaults(Instance *m) {
    m->mode = INSTANTIATED;
    m->time = 0.0;
    m->force = 0.0;
    m->force_parts[0] = m->force_parts[1] = 0.0;
    m->mass = 1.0;
    m->stiffness = 100.0;
    m->damping = 1.0;
    m->x0 = 0.0;
    m->end_time = 1e300;
    m->substeps = 1;
    m->crossings = 0;
    m->steps = 0;
    strcpy(m->label, "spring");
}

static int sign_of(double v) { return (v > 0) - (v < 0); }

static void update_direction(Instance *m) {
    static const char *names[] = {"left", "at rest", "right"};
    snprintf(m->direction, sizeof m->direction, "%s %s", m->label, names[sign_of(m->v) + 1]);
}

/* One communication step of h, in m->substeps Euler steps. */
static void advance(Instance *m, double h) {
    double dt = h / m->substeps;
    double force = m->force + m->force_parts[0] + m->force_parts[1];
    for (int k = 0; k < m->substeps; k++) {
        double before = m->x;
        m->v += dt * (force - m->damping * m->v - m->stiffness * m->x) / m->mass;
        m->x += dt * m->v;
        if ((before < 0) != (m->x < 0)) m->crossings++;
    }
    m->time += h;
    m->steps++;
}

/* ---- lifecycle ---------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)instance; (void)loggingOn; (void)nCategories; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)loggingOn; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    Instance probe = {.environment = instanceEnvironment, .log = logMessage};
    if (!instantiationToken || strcmp(instantiationToken, TOKEN) != 0) {
        log_error(&probe, "fmi3InstantiateCoSimulation", "wrong instantiationToken");
        return NULL;
    }
    if (eventModeUsed) {
        log_error(&probe, "fmi3InstantiateCoSimulation", "event mode is not supported");
        return NULL;
    }
    Instance *m = calloc(1, sizeof *m);
    if (!m) return NULL;
    m->name = strdup(instanceName ? instanceName : "");
    m->environment = instanceEnvironment;
    m->log = logMessage;
    set_defaults(m);
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *m = instance;
    if (!m) return;
    free(m->name);
    free(m);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    Instance *m = instance;
    m->time = startTime;
    m->mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *m = instance;
    if (m->substeps < 1) {
        log_error(m, "fmi3ExitInitializationMode", "substeps must be at least 1");
        return fmi3Error;
    }
    m->x = m->x0;
    m->v = 0.0;
    m->mode = STEPPING;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ((Instance *)instance)->mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    set_defaults(instance);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *m = instance;
    *eventHandlingNeeded = fmi3False;
    *earlyReturn = fmi3False;
    *terminateSimulation = fmi3False;
    if (m->mode != STEPPING) {
        log_error(m, "fmi3DoStep", "not in step mode");
        return fmi3Error;
    }
    if (fabs(currentCommunicationPoint - m->time) > 1e-9 * fmax(1.0, fabs(m->time))) {
        log_error(m, "fmi3DoStep", "the communication point is not the FMU's time");
        return fmi3Error;
    }
    double h = communicationStepSize;
    if (m->time + h >= m->end_time) {
        h = m->end_time - m->time;
        *terminateSimulation = fmi3True;
    }
    advance(m, h);
    if (*terminateSimulation) m->time = m->end_time;
    *lastSuccessfulTime = m->time;
    return fmi3OK;
}

/* ---- getters ------------------------------------------------------------ */

/* How many values the n variables hold, the arrays `state` and
 * `force_parts` holding 2. */
static size_t values_of(const fmi3ValueReference vr[], size_t n) {
    size_t count = 0;
    for (size_t i = 0; i < n; i++) count += vr[i] == VR_STATE || vr[i] == VR_FORCE_PARTS ? 2 : 1;
    return count;
}

/* Fails the call for a value reference the function has no variable of. */
#define UNKNOWN(function, vr)                                                   \
    do {                                                                        \
        char text[64];                                                          \
        snprintf(text, sizeof text, "no variable of this type: %u", (unsigned)(vr)); \
        log_error(m, function, text);                                           \
        return fmi3Error;                                                       \
    } while (0)

/* Fails the call when nValues is not what the variables hold. */
#define COUNT(function, expected)                                          \
    do {                                                                   \
        if (nValues != (expected)) {                                       \
            log_error(m, function, "nValues is not the variables' size"); \
            return fmi3Error;                                              \
        }                                                                  \
    } while (0)

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    COUNT("fmi3GetFloat64", values_of(vr, nvr));
    for (size_t i = 0, k = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: values[k++] = m->time; break;
        case VR_FORCE: values[k++] = m->force; break;
        case VR_FORCE_PARTS:
            values[k++] = m->force_parts[0];
            values[k++] = m->force_parts[1];
            break;
        case VR_X: values[k++] = m->x; break;
        case VR_V: values[k++] = m->v; break;
        case VR_MASS: values[k++] = m->mass; break;
        case VR_STIFFNESS: values[k++] = m->stiffness; break;
        case VR_DAMPING: values[k++] = m->damping; break;
        case VR_X0: values[k++] = m->x0; break;
        case VR_END_TIME: values[k++] = m->end_time; break;
        default: UNKNOWN("fmi3GetFloat64", vr[i]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float32 values[], size_t nValues) {
    Instance *m = instance;
    COUNT("fmi3GetFloat32", values_of(vr, nvr));
    for (size_t i = 0, k = 0; i < nvr; i++) {
        if (vr[i] != VR_STATE) UNKNOWN("fmi3GetFloat32", vr[i]);
        values[k++] = (float)m->x;
        values[k++] = (float)m->v;
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3UInt16 values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != VR_CROSSINGS) UNKNOWN("fmi3GetUInt16", vr[i]);
        values[i] = m->crossings;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int64 values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        switch (vr[i]) {
        case VR_STEPS: values[i] = m->steps; break;
        case VR_SIGN: values[i] = sign_of(m->v); break;
        default: UNKNOWN("fmi3GetInt64", vr[i]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                       fmi3Int8 values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != VR_SUBSTEPS) UNKNOWN("fmi3GetInt8", vr[i]);
        values[i] = m->substeps;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != VR_MOVING_RIGHT) UNKNOWN("fmi3GetBoolean", vr[i]);
        values[i] = m->v > 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        switch (vr[i]) {
        case VR_DIRECTION:
            update_direction(m); /* formatted when asked: a step costs no snprintf */
            values[i] = m->direction;
            break;
        case VR_LABEL: values[i] = m->label; break;
        default: UNKNOWN("fmi3GetString", vr[i]);
        }
    }
    return fmi3OK;
}

/* ---- setters ------------------------------------------------------------ */

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Instance *m = instance;
    COUNT("fmi3SetFloat64", values_of(vr, nvr));
    for (size_t i = 0, k = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_FORCE: m->force = values[k++]; break;
        case VR_FORCE_PARTS:
            m->force_parts[0] = values[k++];
            m->force_parts[1] = values[k++];
            break;
        case VR_MASS: m->mass = values[k++]; break;
        case VR_STIFFNESS: m->stiffness = values[k++]; break;
        case VR_DAMPING: m->damping = values[k++]; break;
        case VR_X0: m->x0 = values[k++]; break;
        case VR_END_TIME: m->end_time = values[k++]; break;
        default: UNKNOWN("fmi3SetFloat64", vr[i]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                       const fmi3Int8 values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != VR_SUBSTEPS) UNKNOWN("fmi3SetInt8", vr[i]);
        m->substeps = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    Instance *m = instance;
    for (size_t i = 0; i < nvr && i < nValues; i++) {
        if (vr[i] != VR_LABEL) UNKNOWN("fmi3SetString", vr[i]);
        snprintf(m->label, sizeof m->label, "%s", values[i] ? values[i] : "");
    }
    return fmi3OK;
}

/* ---- everything else: declared absent, an error if called --------------- */

#define ABSENT(function)                                                    \
    do {                                                                    \
        log_error(instance, function, "not supported by SpringDamper3");    \
        return fmi3Error;                                                   \
    } while (0)

fmi3Instance fmi3InstantiateModelExchange(fmi3String a, fmi3String b, fmi3String c, fmi3Boolean d,
                                          fmi3Boolean e, fmi3InstanceEnvironment f,
                                          fmi3LogMessageCallback g) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g;
    return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String a, fmi3String b, fmi3String c,
                                               fmi3Boolean d, fmi3Boolean e,
                                               fmi3InstanceEnvironment f,
                                               fmi3LogMessageCallback g,
                                               fmi3ClockUpdateCallback h,
                                               fmi3LockPreemptionCallback i,
                                               fmi3UnlockPreemptionCallback j) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g; (void)h; (void)i; (void)j;
    return NULL;
}
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { ABSENT("fmi3EnterEventMode"); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { ABSENT("fmi3EnterStepMode"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { ABSENT("fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { ABSENT("fmi3ExitConfigurationMode"); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { ABSENT("fmi3EnterContinuousTimeMode"); }

/* The getters and setters of the types SpringDamper3 has no variable of. */
#define ABSENT_ACCESS(name, type)                                                         \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,   \
                    type values[], size_t nValues) {                                    \
        (void)vr; (void)nvr; (void)values; (void)nValues;                               \
        ABSENT(#name);                                                                  \
    }
ABSENT_ACCESS(fmi3GetUInt8, fmi3UInt8)
ABSENT_ACCESS(fmi3GetInt16, fmi3Int16)
ABSENT_ACCESS(fmi3GetInt32, fmi3Int32)
ABSENT_ACCESS(fmi3GetUInt32, fmi3UInt32)
ABSENT_ACCESS(fmi3GetUInt64, fmi3UInt64)
ABSENT_ACCESS(fmi3SetFloat32, const fmi3Float32)
ABSENT_ACCESS(fmi3SetUInt8, const fmi3UInt8)
ABSENT_ACCESS(fmi3SetInt16, const fmi3Int16)
ABSENT_ACCESS(fmi3SetUInt16, const fmi3UInt16)
ABSENT_ACCESS(fmi3SetInt32, const fmi3Int32)
ABSENT_ACCESS(fmi3SetUInt32, const fmi3UInt32)
ABSENT_ACCESS(fmi3SetInt64, const fmi3Int64)
ABSENT_ACCESS(fmi3SetUInt64, const fmi3UInt64)
ABSENT_ACCESS(fmi3SetBoolean, const fmi3Boolean)

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values;
    ABSENT("fmi3GetClock");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    (void)vr; (void)nvr; (void)values;
    ABSENT("fmi3SetClock");
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
    (void)vr; (void)nvr; (void)sizes; (void)values; (void)nValues;
    ABSENT("fmi3GetBinary");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    (void)vr; (void)nvr; (void)sizes; (void)values; (void)nValues;
    ABSENT("fmi3SetBinary");
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr,
                                               size_t *n) {
    (void)vr; (void)n;
    ABSENT("fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t a[], fmi3ValueReference b[], size_t c[],
                                       fmi3DependencyKind d[], size_t n) {
    (void)dependent; (void)a; (void)b; (void)c; (void)d; (void)n;
    ABSENT("fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s) { (void)s; ABSENT("fmi3GetFMUState"); }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s) { (void)s; ABSENT("fmi3SetFMUState"); }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s) { (void)s; ABSENT("fmi3FreeFMUState"); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *n) {
    (void)s; (void)n;
    ABSENT("fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n) {
    (void)s; (void)b; (void)n;
    ABSENT("fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t n,
                                   fmi3FMUState *s) {
    (void)b; (void)n; (void)s;
    ABSENT("fmi3DeserializeFMUState");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference a[],
                                        size_t b, const fmi3ValueReference c[], size_t d,
                                        const fmi3Float64 e[], size_t f, fmi3Float64 g[],
                                        size_t h) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g; (void)h;
    ABSENT("fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference a[],
                                    size_t b, const fmi3ValueReference c[], size_t d,
                                    const fmi3Float64 e[], size_t f, fmi3Float64 g[], size_t h) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g; (void)h;
    ABSENT("fmi3GetAdjointDerivative");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                  fmi3Float64 c[], fmi3IntervalQualifier d[]) {
    (void)a; (void)b; (void)c; (void)d;
    ABSENT("fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                   fmi3UInt64 c[], fmi3UInt64 d[], fmi3IntervalQualifier e[]) {
    (void)a; (void)b; (void)c; (void)d; (void)e;
    ABSENT("fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                               fmi3Float64 c[]) {
    (void)a; (void)b; (void)c;
    ABSENT("fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                fmi3UInt64 c[], fmi3UInt64 d[]) {
    (void)a; (void)b; (void)c; (void)d;
    ABSENT("fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                  const fmi3Float64 c[]) {
    (void)a; (void)b; (void)c;
    ABSENT("fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                   const fmi3UInt64 c[], const fmi3UInt64 d[]) {
    (void)a; (void)b; (void)c; (void)d;
    ABSENT("fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                               const fmi3Float64 c[]) {
    (void)a; (void)b; (void)c;
    ABSENT("fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                const fmi3UInt64 c[], const fmi3UInt64 d[]) {
    (void)a; (void)b; (void)c; (void)d;
    ABSENT("fmi3SetShiftFraction");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { ABSENT("fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b,
                                    fmi3Boolean *c, fmi3Boolean *d, fmi3Boolean *e,
                                    fmi3Float64 *f) {
    (void)a; (void)b; (void)c; (void)d; (void)e; (void)f;
    ABSENT("fmi3UpdateDiscreteStates");
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean a, fmi3Boolean *b,
                                       fmi3Boolean *c) {
    (void)a; (void)b; (void)c;
    ABSENT("fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 t) { (void)t; ABSENT("fmi3SetTime"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    ABSENT("fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 d[], size_t n) {
    (void)d; (void)n;
    ABSENT("fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t n) {
    (void)z; (void)n;
    ABSENT("fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    ABSENT("fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    ABSENT("fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)n;
    ABSENT("fmi3GetNumberOfEventIndicators");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)n;
    ABSENT("fmi3GetNumberOfContinuousStates");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference a[], size_t b,
                                    const fmi3Int32 c[], fmi3Float64 d[], size_t e) {
    (void)a; (void)b; (void)c; (void)d; (void)e;
    ABSENT("fmi3GetOutputDerivatives");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference a, fmi3Float64 b) {
    (void)a; (void)b;
    ABSENT("fmi3ActivateModelPartition");
}
