/* Generic FMI 2.0 layer of the native FMUs (see slave.h): the FMI 2.0 calls over slave_core.c,
 * which holds what this layer shares with the FMI 3.0 one (fmi3_slave.c). Co-simulation, and
 * what Model Exchange shares with it (fmi2_model_exchange.c has the Model Exchange functions).
 *
 * Behaves like the PythonFMU slaves' TableSlave (fmu_src/pythonfmu/runtime.py) behind the status shim:
 * every failure is an fmi2Error with a logged message naming the variable and value; the
 * instance stays usable (a later call may succeed); FMU state is a copy of the values, the time
 * and the model's data. The FMI 2.0 calling sequence is enforced (ALLOWED_*, section 4.2.4): a
 * call out of order is an fmi2Error naming the call and the state, and changes nothing. No
 * String variables, no directional derivatives, no input derivatives, no asynchronous steps. */
#include "slave_core.h"

#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "fmi2Functions.h"
#include "model_exchange.h"

/* One instance: the shared part first (a Slave * is an fmi2Component), then the host's
 * callbacks, a copy: the host may free its struct after fmi2Instantiate. */
typedef struct {
    Slave slave;
    fmi2CallbackFunctions callbacks;
} Fmi2Slave;

static void emit(const Slave *s, SlaveStatus status, const char *category, const char *message)
{
    const fmi2CallbackFunctions *callbacks = &((const Fmi2Slave *)s)->callbacks;
    if (callbacks->logger == NULL) return;
    callbacks->logger(callbacks->componentEnvironment, s->instance_name, (fmi2Status)status, category, message);
}

static const SlaveLayer FMI2_LAYER = {{"a Real", "an Integer", "a Boolean"}, 0, emit};

/* Life-cycle states (SlaveCore.mode, numbered as fmi3_slave.c's Mode; slave_restart's zero is
 * instantiated), named as runtime.Phase names them for the PythonFMU set. Co-simulation goes
 * through STEP_MODE, Model Exchange (the section at the end) through EVENT_MODE and
 * CONTINUOUS_TIME_MODE. */
typedef enum { INSTANTIATED, INITIALIZATION_MODE, STEP_MODE, TERMINATED, EVENT_MODE, CONTINUOUS_TIME_MODE } Phase;
static const char *const PHASE_NAMES[SLAVE_MODES] = {"instantiated", "initialization mode", "step mode", "terminated",
                                                     "event mode", "continuous-time mode"};
#define IN(phase) (1u << (phase))
#define ME_PHASES (IN(EVENT_MODE) | IN(CONTINUOUS_TIME_MODE)) /* Model Exchange after initialisation */
#define ALLOWED_ANYWHERE (IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | IN(STEP_MODE) | IN(TERMINATED) | ME_PHASES)
#define ALLOWED_TO_GET (IN(INITIALIZATION_MODE) | IN(STEP_MODE) | IN(TERMINATED) | ME_PHASES)
#define ALLOWED_TO_SET (IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | IN(STEP_MODE) | ME_PHASES)
#define ALLOWED_STATUS (IN(STEP_MODE) | IN(TERMINATED))
typedef char phases_match[(STEP_MODE == SLAVE_STEP_MODE && ME_PHASES == SLAVE_MODEL_EXCHANGE_MODES) ? 1 : -1];

/* Start the FMI call ``function``: NULL (the call returns fmi2Error) for no instance, or after
 * logging when the call is not allowed in the current state (``phases``, a set of IN(phase)). */
static Slave *begin(fmi2Component c, const char *function, unsigned phases)
{
    Slave *s = slave_begin(c);
    if (s == NULL || slave_allowed(s, function, phases, PHASE_NAMES)) return NULL;
    return s;
}

/* End an FMI call with the worse of ``status`` and what was logged during it. */
static fmi2Status finish(Slave *s, fmi2Status status) { return (fmi2Status)slave_finish(s, (SlaveStatus)status); }

/* ------------------------------------------------------------------------ life cycle */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories, const fmi2String categories[])
{
    Slave *s = begin(c, "fmi2SetDebugLogging", ALLOWED_ANYWHERE);
    (void)nCategories; (void)categories;
    if (s == NULL) return fmi2Error;
    s->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation; (void)visible;
    const char *name = instanceName ? instanceName : "?";
    Fmi2Slave probe = {.slave = {.layer = &FMI2_LAYER, .instance_name = (char *)name}};
    if (functions != NULL) probe.callbacks = *functions;
    int model_exchange = N_CONTINUOUS_STATES > 0 && fmuType == fmi2ModelExchange;
    if (fmuType != fmi2CoSimulation && !model_exchange) {
        slave_error(&probe.slave, N_CONTINUOUS_STATES > 0 ? "fmuType = %d is neither fmi2ModelExchange nor fmi2CoSimulation"
                    : "this FMU is for co-simulation only (fmuType = %d)", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        slave_error(&probe.slave, "GUID %s does not match this FMU's %s", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }
    Fmi2Slave *instance = calloc(1, sizeof *instance);
    if (instance == NULL) {
        slave_error(&probe.slave, "out of memory");
        return NULL;
    }
    instance->callbacks = probe.callbacks;
    if (slave_create(&instance->slave, &FMI2_LAYER, name, loggingOn) != 0) {
        free(instance);
        return NULL;
    }
    instance->slave.model_exchange = model_exchange;
    return instance;
}

void fmi2FreeInstance(fmi2Component c)
{
    slave_destroy((Slave *)c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Slave *s = begin(c, "fmi2SetupExperiment", IN(INSTANTIATED));
    (void)toleranceDefined; (void)tolerance;
    if (s == NULL) return fmi2Error;
    if (slave_setup_experiment(s, startTime, stopTimeDefined, stopTime) != STATUS_OK) return fmi2Error;
    return finish(s, fmi2OK);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Slave *s = begin(c, "fmi2EnterInitializationMode", IN(INSTANTIATED));
    if (s == NULL) return fmi2Error;
    s->core.mode = INITIALIZATION_MODE;
    return fmi2OK;
}

/* A failed initialisation (invalid parameters) stays in initialization mode: the host may set
 * other parameters and exit again. */
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Slave *s = begin(c, "fmi2ExitInitializationMode", IN(INITIALIZATION_MODE));
    if (s == NULL) return fmi2Error;
    SlaveStatus status = slave_initialize(s);
    if (status == STATUS_OK) s->core.mode = s->model_exchange ? EVENT_MODE : STEP_MODE;
    return finish(s, (fmi2Status)status);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Slave *s = begin(c, "fmi2Terminate", IN(STEP_MODE) | ME_PHASES);
    if (s == NULL) return fmi2Error;
    s->core.mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Slave *s = begin(c, "fmi2Reset", ALLOWED_ANYWHERE);
    if (s == NULL) return fmi2Error;
    slave_restart(s);
    return fmi2OK;
}

/* ------------------------------------------------------------------------ values */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    Slave *s = begin(c, "fmi2GetReal", ALLOWED_TO_GET);
    if (s == NULL) return fmi2Error;
    fmi2Status status = (fmi2Status)slave_prepare_get(s, vr, nvr, TYPE_REAL);
    for (size_t i = 0; i < nvr && status == fmi2OK; ++i) value[i] = s->core.values[vr[i]];
    return finish(s, status);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    Slave *s = begin(c, "fmi2GetInteger", ALLOWED_TO_GET);
    if (s == NULL) return fmi2Error;
    fmi2Status status = (fmi2Status)slave_prepare_get(s, vr, nvr, TYPE_INTEGER);
    for (size_t i = 0; i < nvr && status == fmi2OK; ++i) value[i] = (fmi2Integer)s->core.values[vr[i]];
    return finish(s, status);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    Slave *s = begin(c, "fmi2GetBoolean", ALLOWED_TO_GET);
    if (s == NULL) return fmi2Error;
    fmi2Status status = (fmi2Status)slave_prepare_get(s, vr, nvr, TYPE_BOOLEAN);
    for (size_t i = 0; i < nvr && status == fmi2OK; ++i) value[i] = s->core.values[vr[i]] != 0.0;
    return finish(s, status);
}

static fmi2Status no_strings(fmi2Component c, const char *function, unsigned phases, size_t nvr)
{
    Slave *s = begin(c, function, phases);
    if (s == NULL) return fmi2Error;
    return (fmi2Status)slave_no_strings(s, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr; (void)value;
    return no_strings(c, "fmi2GetString", ALLOWED_TO_GET, nvr);
}

static fmi2Status set_values(fmi2Component c, const char *function, const fmi2ValueReference vr[], size_t nvr,
                             int type, const fmi2Real *reals, const fmi2Integer *integers, const fmi2Boolean *booleans)
{
    Slave *s = begin(c, function, ALLOWED_TO_SET);
    if (s == NULL) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        double value = reals ? reals[i] : integers ? (double)integers[i] : (booleans[i] != fmi2False);
        slave_set(s, vr[i], type, value);
    }
    return finish(s, fmi2OK);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, "fmi2SetReal", vr, nvr, TYPE_REAL, value, NULL, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values(c, "fmi2SetInteger", vr, nvr, TYPE_INTEGER, NULL, value, NULL);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, "fmi2SetBoolean", vr, nvr, TYPE_BOOLEAN, NULL, NULL, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr; (void)value;
    return no_strings(c, "fmi2SetString", ALLOWED_TO_SET, nvr);
}

/* ------------------------------------------------------------------------ stepping */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Slave *s = begin(c, "fmi2DoStep", IN(STEP_MODE));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s == NULL) return fmi2Error;
    return finish(s, (fmi2Status)slave_step(s, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Slave *s = begin(c, "fmi2CancelStep", IN(STEP_MODE));
    if (s == NULL) return fmi2Error;
    slave_error(s, "fmi2CancelStep: doStep is synchronous, there is no step to cancel");
    return fmi2Error;
}

static fmi2Status no_status(fmi2Component c, const char *function, int kind)
{
    Slave *s = begin(c, function, ALLOWED_STATUS);
    if (s == NULL) return fmi2Error;
    slave_error(s, "status kind %d is not provided (doStep is synchronous)", kind);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)value;
    return no_status(c, "fmi2GetStatus", (int)s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    Slave *s = begin(c, "fmi2GetRealStatus", ALLOWED_STATUS);
    if (s == NULL) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime) return no_status(c, "fmi2GetRealStatus", (int)kind);
    *value = s->core.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)value;
    return no_status(c, "fmi2GetIntegerStatus", (int)s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    Slave *s = begin(c, "fmi2GetBooleanStatus", ALLOWED_STATUS);
    if (s == NULL) return fmi2Error;
    if (kind != fmi2Terminated) return no_status(c, "fmi2GetBooleanStatus", (int)kind);
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)value;
    return no_status(c, "fmi2GetStringStatus", (int)s);
}

/* ------------------------------------------------------------------------ unsupported capabilities */
static fmi2Status unsupported(fmi2Component c, const char *function, const char *capability)
{
    Slave *s = begin(c, function, ALLOWED_ANYWHERE);
    if (s == NULL) return fmi2Error;
    return (fmi2Status)slave_unsupported(s, function, capability);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

/* ------------------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Slave *s = begin(c, "fmi2GetFMUstate", ALLOWED_ANYWHERE);
    if (s == NULL || state == NULL) return fmi2Error;
    void *saved = slave_get_state(s, *state);
    if (saved == NULL) return fmi2Error;
    *state = saved;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Slave *s = begin(c, "fmi2SetFMUstate", ALLOWED_ANYWHERE);
    if (s == NULL) return fmi2Error;
    return (fmi2Status)slave_set_state(s, state, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    slave_free_state(state);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    (void)state;
    if (begin(c, "fmi2SerializedFMUstateSize", ALLOWED_ANYWHERE) == NULL || size == NULL) return fmi2Error;
    *size = slave_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size)
{
    Slave *s = begin(c, "fmi2SerializeFMUstate", ALLOWED_ANYWHERE);
    if (s == NULL) return fmi2Error;
    return (fmi2Status)slave_serialize(s, state, (unsigned char *)serializedState, size, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate *state)
{
    Slave *s = begin(c, "fmi2DeSerializeFMUstate", ALLOWED_ANYWHERE);
    if (s == NULL || state == NULL) return fmi2Error;
    void *saved = slave_deserialize(s, (const unsigned char *)serializedState, size);
    if (saved == NULL) return fmi2Error;
    *state = saved;
    return fmi2OK;
}

/* ------------------------------------------------------------------------ Model Exchange */
#if N_CONTINUOUS_STATES > 0
/* The models with continuous states: the calls over model_exchange.c, in the states of FMI 2.0's
 * Model Exchange calling sequence (section 3.2.3): fmi2ExitInitializationMode enters event mode,
 * fmi2EnterContinuousTimeMode and fmi2EnterEventMode switch between the modes. No event
 * indicators, no time events, no discrete states: fmi2NewDiscreteStates asks for nothing. */
#define AFTER_INITIALIZATION (ME_PHASES | IN(TERMINATED))

/* begin() for a Model Exchange call: NULL after logging for a co-simulation instance too. */
static Slave *begin_me(fmi2Component c, const char *function, unsigned phases)
{
    Slave *s = slave_begin(c);
    return s == NULL || me_instance(s, function) ? NULL : begin(c, function, phases);
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Slave *s = begin_me(c, "fmi2EnterEventMode", IN(EVENT_MODE) | IN(CONTINUOUS_TIME_MODE));
    if (s == NULL) return fmi2Error;
    s->core.mode = EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    Slave *s = begin_me(c, "fmi2NewDiscreteStates", IN(EVENT_MODE));
    if (s == NULL) return fmi2Error;
    if (eventInfo == NULL) {
        slave_error(s, "fmi2NewDiscreteStates: eventInfo is NULL");
        return fmi2Error;
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    Slave *s = begin_me(c, "fmi2EnterContinuousTimeMode", IN(EVENT_MODE));
    if (s == NULL) return fmi2Error;
    s->core.mode = CONTINUOUS_TIME_MODE;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    Slave *s = begin_me(c, "fmi2CompletedIntegratorStep", IN(CONTINUOUS_TIME_MODE));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s == NULL) return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        slave_error(s, "fmi2CompletedIntegratorStep: enterEventMode or terminateSimulation is NULL");
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    model_completed_step(s);
    return finish(s, fmi2OK);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    Slave *s = begin_me(c, "fmi2SetTime", IN(EVENT_MODE) | IN(CONTINUOUS_TIME_MODE));
    return s == NULL ? fmi2Error : finish(s, (fmi2Status)me_set_time(s, "fmi2SetTime", time));
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Slave *s = begin_me(c, "fmi2SetContinuousStates", IN(CONTINUOUS_TIME_MODE));
    return s == NULL ? fmi2Error : finish(s, (fmi2Status)me_set_states(s, "fmi2SetContinuousStates", "nx", x, nx));
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    Slave *s = begin_me(c, "fmi2GetDerivatives", IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi2Error : finish(s, (fmi2Status)me_get_derivatives(s, "fmi2GetDerivatives", "nx", derivatives, nx));
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    Slave *s = begin_me(c, "fmi2GetEventIndicators", IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi2Error
                     : finish(s, (fmi2Status)me_get_event_indicators(s, "fmi2GetEventIndicators", "ni", eventIndicators, ni));
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Slave *s = begin_me(c, "fmi2GetContinuousStates", IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi2Error : finish(s, (fmi2Status)me_get_states(s, "fmi2GetContinuousStates", "nx", x, nx));
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    Slave *s = begin_me(c, "fmi2GetNominalsOfContinuousStates", IN(INSTANTIATED) | AFTER_INITIALIZATION);
    return s == NULL ? fmi2Error
                     : finish(s, (fmi2Status)me_get_nominals(s, "fmi2GetNominalsOfContinuousStates", "nx", x_nominal, nx));
}
#endif
