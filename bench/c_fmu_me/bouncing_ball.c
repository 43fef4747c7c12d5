/*
 * BouncingBallME: a ball bouncing on the floor, as an FMI 2.0
 * model-exchange FMU in C: the host integrates its states.
 *
 *     h' = v,   v' = -g,   and when h falls through 0:  v <- -e v
 *
 * States h (m) and v (m/s), outputs h, v and the Integer `bounces`;
 * parameters `g` (default 9.81 m/s^2), `e` (the coefficient of
 * restitution, default 0.8), `h0_m` (the height it is dropped from at
 * rest, default 1 m) and `stop_time_s` (default 1e300 s, never): a time
 * event there ends the simulation (terminateSimulation); and the Boolean
 * `ends_at_rest` (default false): once the ball rests, the next
 * fmi2CompletedIntegratorStep ends the simulation. With the parameter
 * `step_event_period_s` > 0, fmi2CompletedIntegratorStep asks for a step
 * event (enterEventMode) at the first completed step at or after each
 * multiple of it (within 1 ns); the event iteration that follows counts it
 * in the Integer `step_events` and changes nothing else. The one event indicator is h: a bounce is a state
 * event where h reaches 0 going down, handled in fmi2NewDiscreteStates,
 * which puts the ball at h = 0 going up at e times its speed. A bounce
 * slower than 1e-6 m/s leaves the ball resting on the floor (g no longer
 * accelerates it), so that the bounces do not pile up in finite time.
 *
 * Between bounces the states are polynomials of degree 2 in time, which a
 * fourth-order Runge-Kutta step integrates exactly up to rounding: the
 * bounce times and heights are those of the analytic solution to the
 * precision the host locates the zero of h with.
 *
 * What is supported: model exchange, any number of instances, Real and
 * Integer get, Real set of the parameters and states. Everything optional
 * (FMU state, directional derivatives) is declared absent and its function
 * returns fmi2Error. Build with bench/build_c_fmu.py --fmu BouncingBallME.
 */

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* Must equal the guid of modelDescription.xml. */
#define GUID "{0c7e58a2-3d41-4b9a-a6f2-8e15d9b4c7a0}"

/* Real value references, as in modelDescription.xml. */
enum { VR_H, VR_DER_H, VR_V, VR_DER_V, VR_G, VR_E, VR_H0, VR_STOP_TIME, VR_STEP_PERIOD, N_REALS };
/* Integer value references. */
enum { VR_BOUNCES, VR_STEP_EVENTS };
/* Boolean value references. */
enum { VR_ENDS_AT_REST };

/* Slower bounces than this leave the ball resting (m/s). */
#define REST_SPEED 1e-6

typedef struct {
    fmi2Real r[N_REALS];
    fmi2Integer bounces;
    fmi2Integer step_events;
    int step_event_pending;
    fmi2Real next_step_event;
    int resting;
    fmi2Boolean ends_at_rest;
    fmi2Real time;
    char *name;
    fmi2CallbackFunctions functions;
} Instance;

#define LOG_ERROR(inst, ...)                                                           \
    (inst)->functions.logger((inst)->functions.componentEnvironment, (inst)->name,     \
                             fmi2Error, "logStatusError", __VA_ARGS__)

/* The derivatives at the current states. */
static void derivatives(Instance *inst) {
    inst->r[VR_DER_H] = inst->r[VR_V];
    inst->r[VR_DER_V] = inst->resting ? 0.0 : -inst->r[VR_G];
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    LOG_ERROR((Instance *)c, "%s is not supported by this FMU", function);
    return fmi2Error;
}

/* ---- Common functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    (void)c, (void)on, (void)n, (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resources, (void)visible, (void)loggingOn;
    if (!functions || !functions->logger || !name || !*name) {
        return NULL;
    }
    Instance early = {.name = (char *)name, .functions = *functions};
    if (type != fmi2ModelExchange) {
        LOG_ERROR(&early, "fmi2Instantiate: this FMU is for model exchange only");
        return NULL;
    }
    if (!guid || strcmp(guid, GUID) != 0) {
        LOG_ERROR(&early, "fmi2Instantiate: GUID \"%s\" is not this FMU's", guid ? guid : "");
        return NULL;
    }
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) {
        return NULL;
    }
    inst->name = strdup(name);
    inst->functions = *functions;
    inst->r[VR_G] = 9.81;
    inst->r[VR_E] = 0.8;
    inst->r[VR_H0] = 1.0;
    inst->r[VR_STOP_TIME] = 1e300;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (inst) {
        free(inst->name);
        free(inst);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = c;
    if (!(inst->r[VR_G] > 0.0) || !(inst->r[VR_E] >= 0.0 && inst->r[VR_E] <= 1.0)) {
        LOG_ERROR(inst, "g = %g must be > 0 and e = %g in [0, 1]", inst->r[VR_G], inst->r[VR_E]);
        return fmi2Error;
    }
    inst->r[VR_H] = inst->r[VR_H0];
    inst->r[VR_V] = 0.0;
    inst->bounces = 0;
    inst->step_events = 0;
    inst->step_event_pending = 0;
    inst->next_step_event = inst->time + inst->r[VR_STEP_PERIOD];
    derivatives(inst);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) { return unsupported(c, "fmi2Reset"); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *inst = c;
    derivatives(inst);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) {
            LOG_ERROR(inst, "fmi2GetReal: no Real variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = inst->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_BOUNCES && vr[i] != VR_STEP_EVENTS) {
            LOG_ERROR(inst, "fmi2GetInteger: no Integer variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = vr[i] == VR_BOUNCES ? inst->bounces : inst->step_events;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_ENDS_AT_REST) {
            LOG_ERROR(inst, "fmi2GetBoolean: no Boolean variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = inst->ends_at_rest;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr, (void)value;
    return nvr ? unsupported(c, "fmi2GetString of a variable") : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_G && vr[i] != VR_E && vr[i] != VR_H0 && vr[i] != VR_STOP_TIME &&
            vr[i] != VR_STEP_PERIOD) {
            LOG_ERROR(inst, "fmi2SetReal: value reference %u is not a parameter", vr[i]);
            return fmi2Error;
        }
        inst->r[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr, (void)value;
    return nvr ? unsupported(c, "fmi2SetInteger of a variable") : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_ENDS_AT_REST) {
            LOG_ERROR(inst, "fmi2SetBoolean: no Boolean variable has value reference %u", vr[i]);
            return fmi2Error;
        }
        inst->ends_at_rest = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr, (void)value;
    return nvr ? unsupported(c, "fmi2SetString of a variable") : fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s, (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s, (void)b, (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b, (void)n, (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- Model exchange ---- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Instance *inst = c;
    if (!inst->resting && inst->r[VR_H] <= 0.0 && inst->r[VR_V] < 0.0) {
        inst->r[VR_H] = 0.0;
        inst->r[VR_V] = -inst->r[VR_E] * inst->r[VR_V];
        inst->bounces++;
        if (inst->r[VR_V] < REST_SPEED) {
            inst->r[VR_V] = 0.0;
            inst->resting = 1;
        }
        info->valuesOfContinuousStatesChanged = fmi2True;
    } else {
        info->valuesOfContinuousStatesChanged = fmi2False;
    }
    if (inst->step_event_pending) {
        inst->step_events++;
        inst->step_event_pending = 0;
    }
    const fmi2Real stop = inst->r[VR_STOP_TIME];
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = inst->time >= stop ? fmi2True : fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = inst->time < stop && stop < 1e299 ? fmi2True : fmi2False;
    info->nextEventTime = stop;
    derivatives(inst);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    Instance *inst = c;
    (void)noSetPrior;
    const fmi2Real period = inst->r[VR_STEP_PERIOD];
    inst->step_event_pending = period > 0.0 && inst->time >= inst->next_step_event - 1e-9;
    if (inst->step_event_pending) {
        inst->next_step_event += period;
    }
    *enterEventMode = inst->step_event_pending ? fmi2True : fmi2False;
    *terminateSimulation = inst->resting && inst->ends_at_rest ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ((Instance *)c)->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *inst = c;
    if (nx != 2) {
        LOG_ERROR(inst, "fmi2SetContinuousStates: %zu states, this FMU has 2", nx);
        return fmi2Error;
    }
    inst->r[VR_H] = x[0];
    inst->r[VR_V] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance *inst = c;
    if (nx != 2) {
        LOG_ERROR(inst, "fmi2GetDerivatives: %zu states, this FMU has 2", nx);
        return fmi2Error;
    }
    derivatives(inst);
    dx[0] = inst->r[VR_DER_H];
    dx[1] = inst->r[VR_DER_V];
    return fmi2OK;
}

/* The event indicator: the height, while the ball is not resting. Right
 * after a bounce h is 0, the side "z <= 0"; the host's sides are z > 0 and
 * z <= 0, so the indicator is nudged to DBL_MIN then: the ball is up. */
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t ni) {
    Instance *inst = c;
    if (ni != 1) {
        LOG_ERROR(inst, "fmi2GetEventIndicators: %zu indicators, this FMU has 1", ni);
        return fmi2Error;
    }
    const fmi2Real h = inst->r[VR_H];
    z[0] = inst->resting ? 1.0 : (h == 0.0 && inst->r[VR_V] > 0.0) ? DBL_MIN : h;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *inst = c;
    if (nx != 2) {
        LOG_ERROR(inst, "fmi2GetContinuousStates: %zu states, this FMU has 2", nx);
        return fmi2Error;
    }
    x[0] = inst->r[VR_H];
    x[1] = inst->r[VR_V];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx; i++) {
        x[i] = 1.0;
    }
    return fmi2OK;
}
