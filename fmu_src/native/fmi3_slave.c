/* Generic FMI 3.0 co-simulation layer of the native FMUs (see slave.h): the FMI 3.0 calls over
 * slave_core.c, which holds what this layer shares with the FMI 2.0 one (fmi2_slave.c), so that
 * both serve the same models with the same checks and messages.
 *
 * Variables: Real -> Float64, Integer -> Int32, Boolean -> Boolean (scalars: nValues must equal
 * the number of value references). The calling sequence follows FMI 3.0's state machine for
 * co-simulation without event mode: Instantiated -> (fmi3EnterInitializationMode)
 * InitializationMode -> (fmi3ExitInitializationMode) StepMode -> (fmi3Terminate) Terminated;
 * fmi3Reset from any state back to Instantiated. A call in a state that does not allow it is
 * refused with fmi3Error and a message naming the call, the state and where it is allowed. As in
 * the FMI 2.0 layer, a failed call leaves the instance usable in the state it was in (a failed
 * fmi3ExitInitializationMode stays in InitializationMode: set the parameter again and retry).
 * The life-cycle state is part of the FMU state (SlaveCore.mode).
 *
 * Model Exchange (the models with continuous states, the plants; the section at the end, over
 * model_exchange.c): fmi3ExitInitializationMode then enters EventMode, and the instance moves
 * between EventMode and ContinuousTimeMode; fmi3DoStep is refused there as in any state but
 * StepMode.
 *
 * Not provided, refused with fmi3Error and a message: Model Exchange for the models without
 * continuous states, Scheduled Execution, event mode in co-simulation, clocks, configuration mode, the types other than Float64, Int32 and Boolean,
 * directional and adjoint derivatives, output derivatives, per-element dependencies. */
#include "slave_core.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"
#include "fmi3Functions.h"
#include "model_exchange.h"

/* FMI 3.0 numbers its statuses as SlaveStatus does. */
typedef char status_numbers_match[(fmi3OK == (int)STATUS_OK && fmi3Warning == (int)STATUS_WARNING &&
                                   fmi3Discard == (int)STATUS_DISCARD && fmi3Error == (int)STATUS_ERROR &&
                                   fmi3Fatal == (int)STATUS_FATAL) ? 1 : -1];

/* Life-cycle states (SlaveCore.mode; slave_restart's zero is Instantiated). */
typedef enum { INSTANTIATED, INITIALIZATION_MODE, STEP_MODE, TERMINATED, EVENT_MODE, CONTINUOUS_TIME_MODE, N_MODES } Mode;
static const char *const MODE_NAMES[N_MODES] = {"Instantiated", "InitializationMode", "StepMode", "Terminated",
                                                "EventMode", "ContinuousTimeMode"};
typedef char modes_match[N_MODES == SLAVE_MODES ? 1 : -1]; /* slave_core.c checks a restored mode against SLAVE_MODES */
#define IN(mode) (1u << (mode))
#define ME_MODES (IN(EVENT_MODE) | IN(CONTINUOUS_TIME_MODE)) /* Model Exchange after initialisation */
#define ANY_MODE (IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | IN(STEP_MODE) | IN(TERMINATED) | ME_MODES)
#define GET_MODES (IN(INITIALIZATION_MODE) | IN(STEP_MODE) | IN(TERMINATED) | ME_MODES)
#define SET_MODES (IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | IN(STEP_MODE) | ME_MODES)
typedef char me_modes_match[(STEP_MODE == SLAVE_STEP_MODE && ME_MODES == SLAVE_MODEL_EXCHANGE_MODES) ? 1 : -1];

/* One instance: the shared part first (a Slave * is an fmi3Instance), then the host's logger. */
typedef struct {
    Slave slave;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Fmi3Slave;

static void emit(const Slave *s, SlaveStatus status, const char *category, const char *message)
{
    const Fmi3Slave *instance = (const Fmi3Slave *)s;
    if (instance->log_message == NULL) return;
    instance->log_message(instance->environment, (fmi3Status)status, category, message);
}

static const SlaveLayer FMI3_LAYER = {{"a Float64", "an Int32", "a Boolean"}, 1, emit};

/* Start the FMI call ``function``: NULL (the call returns fmi3Error) for no instance, or after
 * logging when the call is not allowed in the current state (``modes``, a set of IN(mode)). */
static Slave *begin(fmi3Instance instance, const char *function, unsigned modes)
{
    Slave *s = slave_begin(instance);
    if (s == NULL || slave_allowed(s, function, modes, MODE_NAMES)) return NULL;
    return s;
}

static fmi3Status finish(const Slave *s, SlaveStatus status) { return (fmi3Status)slave_finish(s, status); }

/* A call of a capability this FMU does not declare. */
static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *capability)
{
    Slave *s = begin(instance, function, ANY_MODE);
    return s == NULL ? fmi3Error : (fmi3Status)slave_unsupported(s, function, capability);
}

/* ------------------------------------------------------------------------ life cycle */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    Slave *s = begin(instance, "fmi3SetDebugLogging", ANY_MODE);
    (void)nCategories; (void)categories;
    if (s == NULL) return fmi3Error;
    s->logging_on = loggingOn;
    return fmi3OK;
}

/* Log an instantiation failure through the host's logger (there is no instance yet). */
static void refuse_instance(const char *name, fmi3InstanceEnvironment environment, fmi3LogMessageCallback log_message,
                            const char *reason)
{
    Fmi3Slave probe = {.slave = {.layer = &FMI3_LAYER, .instance_name = (char *)name}, .environment = environment,
                       .log_message = log_message};
    slave_error(&probe.slave, "%s", reason);
}

/* A new instance, after checking the token; NULL after logging. */
static fmi3Instance instantiate(const char *name, fmi3String instantiationToken, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage,
                                int model_exchange)
{
    char reason[256];
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0) {
        snprintf(reason, sizeof reason, "instantiation token %s does not match this FMU's %s",
                 instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
        refuse_instance(name, instanceEnvironment, logMessage, reason);
        return NULL;
    }
    Fmi3Slave *instance = calloc(1, sizeof *instance);
    if (instance == NULL) {
        refuse_instance(name, instanceEnvironment, logMessage, "out of memory");
        return NULL;
    }
    instance->environment = instanceEnvironment;
    instance->log_message = logMessage;
    if (slave_create(&instance->slave, &FMI3_LAYER, name, loggingOn) != 0) {
        free(instance);
        return NULL;
    }
    instance->slave.model_exchange = model_exchange;
    return instance; /* slave_create's core.mode is 0: INSTANTIATED */
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* doStep never returns early and has no intermediate updates */
    const char *name = instanceName ? instanceName : "?";
    if (eventModeUsed) {
        refuse_instance(name, instanceEnvironment, logMessage,
                        "event mode is not provided (modelDescription.xml: hasEventMode is false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        refuse_instance(name, instanceEnvironment, logMessage,
                        "intermediate variables are not provided (modelDescription.xml: providesIntermediateUpdate is false)");
        return NULL;
    }
    return instantiate(name, instantiationToken, loggingOn, instanceEnvironment, logMessage, 0);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath; (void)visible;
    const char *name = instanceName ? instanceName : "?";
    if (N_CONTINUOUS_STATES == 0) {
        refuse_instance(name, instanceEnvironment, logMessage,
                        "this FMU is for co-simulation only (fmi3InstantiateModelExchange)");
        return NULL;
    }
    return instantiate(name, instantiationToken, loggingOn, instanceEnvironment, logMessage, 1);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn; (void)clockUpdate;
    (void)lockPreemption; (void)unlockPreemption;
    refuse_instance(instanceName ? instanceName : "?", instanceEnvironment, logMessage,
                    "this FMU is for co-simulation only (fmi3InstantiateScheduledExecution)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    slave_destroy((Slave *)instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Slave *s = begin(instance, "fmi3EnterInitializationMode", IN(INSTANTIATED));
    (void)toleranceDefined; (void)tolerance;
    if (s == NULL) return fmi3Error;
    if (slave_setup_experiment(s, startTime, stopTimeDefined, stopTime) != STATUS_OK) return fmi3Error;
    s->core.mode = INITIALIZATION_MODE;
    return finish(s, STATUS_OK);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Slave *s = begin(instance, "fmi3ExitInitializationMode", IN(INITIALIZATION_MODE));
    if (s == NULL) return fmi3Error;
    SlaveStatus status = slave_initialize(s);
    if (status == STATUS_OK) s->core.mode = s->model_exchange ? EVENT_MODE : STEP_MODE;
    return finish(s, status);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    Slave *s = begin(instance, "fmi3Terminate", IN(STEP_MODE) | ME_MODES);
    if (s == NULL) return fmi3Error;
    s->core.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    Slave *s = begin(instance, "fmi3Reset", ANY_MODE);
    if (s == NULL) return fmi3Error;
    slave_restart(s);
    return fmi3OK;
}

/* ------------------------------------------------------------------------ values */
/* Scalars only: one value per value reference. */
static int check_count(Slave *s, const char *function, size_t nvr, size_t nValues)
{
    if (nValues == nvr) return 0;
    slave_error(s, "%s: nValues = %zu, expected %zu (every variable is a scalar)", function, nValues, nvr);
    return -1;
}

/* fmi3Get<T> of a type this layer serves. */
#define GET_VALUES(T, TYPE, VALUE)                                                                                   \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3##T value[], \
                          size_t nValues)                                                                     \
    {                                                                                                         \
        Slave *s = begin(instance, "fmi3Get" #T, GET_MODES);                                                  \
        if (s == NULL) return fmi3Error;                                                                      \
        if (check_count(s, "fmi3Get" #T, nvr, nValues)) return fmi3Error;                                     \
        SlaveStatus status = slave_prepare_get(s, vr, nvr, TYPE);                                             \
        for (size_t i = 0; i < nvr && status == STATUS_OK; ++i) value[i] = VALUE(i);                          \
        return finish(s, status);                                                                             \
    }

/* fmi3Set<T> of a type this layer serves. */
#define SET_VALUES(T, TYPE)                                                                                   \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,                  \
                          const fmi3##T value[], size_t nValues)                                              \
    {                                                                                                         \
        Slave *s = begin(instance, "fmi3Set" #T, SET_MODES);                                                  \
        if (s == NULL) return fmi3Error;                                                                      \
        if (check_count(s, "fmi3Set" #T, nvr, nValues)) return fmi3Error;                                     \
        for (size_t i = 0; i < nvr; ++i) slave_set(s, vr[i], TYPE, (double)value[i]);                         \
        return finish(s, STATUS_OK);                                                                          \
    }

#define FLOAT64_VALUE(i) (vr[i] == VR_TIME ? s->core.time : s->core.values[vr[i]]) /* the time too */
#define INT32_VALUE(i) ((fmi3Int32)s->core.values[vr[i]])
#define BOOLEAN_VALUE(i) (s->core.values[vr[i]] != 0.0)
GET_VALUES(Float64, TYPE_REAL, FLOAT64_VALUE)
GET_VALUES(Int32, TYPE_INTEGER, INT32_VALUE)
GET_VALUES(Boolean, TYPE_BOOLEAN, BOOLEAN_VALUE)
SET_VALUES(Float64, TYPE_REAL)
SET_VALUES(Int32, TYPE_INTEGER)
SET_VALUES(Boolean, TYPE_BOOLEAN)

/* A type of which the FMU has no variable: fmi3Error unless no value reference is named. */
static fmi3Status no_variables(fmi3Instance instance, const char *function, unsigned modes, size_t nvr,
                               const char *type)
{
    Slave *s = begin(instance, function, modes);
    if (s == NULL) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    slave_error(s, "%s: this FMU has no %s variables", function, type);
    return fmi3Error;
}

#define NO_VARIABLES(T)                                                                                       \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3##T value[], \
                          size_t nValues)                                                                     \
    {                                                                                                         \
        (void)vr; (void)value; (void)nValues;                                                                 \
        return no_variables(instance, "fmi3Get" #T, GET_MODES, nvr, #T);                                      \
    }                                                                                                         \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,                  \
                          const fmi3##T value[], size_t nValues)                                              \
    {                                                                                                         \
        (void)vr; (void)value; (void)nValues;                                                                 \
        return no_variables(instance, "fmi3Set" #T, SET_MODES, nvr, #T);                                      \
    }

NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String value[],
                         size_t nValues)
{
    Slave *s = begin(instance, "fmi3GetString", GET_MODES);
    (void)vr; (void)value; (void)nValues;
    return s == NULL ? fmi3Error : (fmi3Status)slave_no_strings(s, nvr);
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String value[],
                         size_t nValues)
{
    Slave *s = begin(instance, "fmi3SetString", SET_MODES);
    (void)vr; (void)value; (void)nValues;
    return s == NULL ? fmi3Error : (fmi3Status)slave_no_strings(s, nvr);
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3GetBinary", GET_MODES, nvr, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)vr; (void)valueSizes; (void)values; (void)nValues;
    return no_variables(instance, "fmi3SetBinary", SET_MODES, nvr, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    (void)vr; (void)values;
    return no_variables(instance, "fmi3GetClock", GET_MODES, nvr, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    (void)vr; (void)values;
    return no_variables(instance, "fmi3SetClock", SET_MODES, nvr, "Clock");
}

/* ------------------------------------------------------------------------ stepping */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    Slave *s = begin(instance, "fmi3DoStep", IN(STEP_MODE));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s == NULL) return fmi3Error;
    SlaveStatus status = slave_step(s, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = s->core.time;
    return finish(s, status);
}

/* ------------------------------------------------------------------------ FMU state */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    Slave *s = begin(instance, "fmi3GetFMUState", ANY_MODE);
    if (s == NULL || state == NULL) return fmi3Error;
    void *saved = slave_get_state(s, *state);
    if (saved == NULL) return fmi3Error;
    *state = saved;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state)
{
    Slave *s = begin(instance, "fmi3SetFMUState", ANY_MODE);
    return s == NULL ? fmi3Error : (fmi3Status)slave_set_state(s, state, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state)
{
    (void)instance;
    slave_free_state(state);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size)
{
    (void)state;
    if (begin(instance, "fmi3SerializedFMUStateSize", ANY_MODE) == NULL || size == NULL) return fmi3Error;
    *size = slave_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte serializedState[], size_t size)
{
    Slave *s = begin(instance, "fmi3SerializeFMUState", ANY_MODE);
    return s == NULL ? fmi3Error : (fmi3Status)slave_serialize(s, state, serializedState, size, "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state)
{
    Slave *s = begin(instance, "fmi3DeserializeFMUState", ANY_MODE);
    if (s == NULL || state == NULL) return fmi3Error;
    void *saved = slave_deserialize(s, serializedState, size);
    if (saved == NULL) return fmi3Error;
    *state = saved;
    return fmi3OK;
}

/* ------------------------------------------------------------------------ unsupported capabilities */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference; (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies is false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies", "providesPerElementDependencies is false");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives is false");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

#define NO_CONFIGURATION "no structural parameters"
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterConfigurationMode", NO_CONFIGURATION);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3ExitConfigurationMode", NO_CONFIGURATION);
}

#define NO_EVENT_MODE "hasEventMode is false"
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterStepMode", NO_EVENT_MODE); }

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}


#define NO_CLOCKS "no Clock variables"
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[])
{
    (void)vr; (void)nvr; (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
{
    (void)vr; (void)nvr; (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr; (void)nvr; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference; (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition", NO_CLOCKS);
}

/* Model Exchange: the interface is not declared (a co-simulation FMU). */
/* ------------------------------------------------------------------------ Model Exchange */
#if N_CONTINUOUS_STATES > 0
/* The models with continuous states: the calls over model_exchange.c, in the states of FMI 3.0's
 * Model Exchange state machine. No event indicators, no time events, no discrete states:
 * fmi3UpdateDiscreteStates asks for nothing. */
#define AFTER_INITIALIZATION (ME_MODES | IN(TERMINATED))

/* begin() for a Model Exchange call: NULL after logging for a co-simulation instance too. */
static Slave *begin_me(fmi3Instance instance, const char *function, unsigned modes)
{
    Slave *s = slave_begin(instance);
    return s == NULL || me_instance(s, function) ? NULL : begin(instance, function, modes);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    Slave *s = begin_me(instance, "fmi3EnterEventMode", IN(CONTINUOUS_TIME_MODE));
    if (s == NULL) return fmi3Error;
    s->core.mode = EVENT_MODE;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    Slave *s = begin_me(instance, "fmi3UpdateDiscreteStates", IN(EVENT_MODE));
    if (s == NULL) return fmi3Error;
    fmi3Boolean *flags[] = {discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged,
                            valuesOfContinuousStatesChanged, nextEventTimeDefined};
    for (size_t i = 0; i < sizeof flags / sizeof flags[0]; ++i)
        if (flags[i] != NULL) *flags[i] = fmi3False;
    if (nextEventTime != NULL) *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    Slave *s = begin_me(instance, "fmi3EnterContinuousTimeMode", IN(EVENT_MODE));
    if (s == NULL) return fmi3Error;
    s->core.mode = CONTINUOUS_TIME_MODE;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    Slave *s = begin_me(instance, "fmi3CompletedIntegratorStep", IN(CONTINUOUS_TIME_MODE));
    (void)noSetFMUStatePriorToCurrentPoint;
    if (s == NULL) return fmi3Error;
    if (enterEventMode != NULL) *enterEventMode = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    model_completed_step(s);
    return finish(s, STATUS_OK);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    Slave *s = begin_me(instance, "fmi3SetTime", IN(EVENT_MODE) | IN(CONTINUOUS_TIME_MODE));
    return s == NULL ? fmi3Error : finish(s, me_set_time(s, "fmi3SetTime", time));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t n)
{
    const char *function = "fmi3SetContinuousStates";
    Slave *s = begin_me(instance, function, IN(CONTINUOUS_TIME_MODE));
    return s == NULL ? fmi3Error : finish(s, me_set_states(s, function, "nContinuousStates", continuousStates, n));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    const char *function = "fmi3GetContinuousStateDerivatives";
    Slave *s = begin_me(instance, function, IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi3Error : finish(s, me_get_derivatives(s, function, "nContinuousStates", derivatives, n));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t n)
{
    const char *function = "fmi3GetEventIndicators";
    Slave *s = begin_me(instance, function, IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi3Error : finish(s, me_get_event_indicators(s, function, "nEventIndicators", eventIndicators, n));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t n)
{
    const char *function = "fmi3GetContinuousStates";
    Slave *s = begin_me(instance, function, IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi3Error : finish(s, me_get_states(s, function, "nContinuousStates", continuousStates, n));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    const char *function = "fmi3GetNominalsOfContinuousStates";
    Slave *s = begin_me(instance, function, IN(INSTANTIATED) | IN(INITIALIZATION_MODE) | AFTER_INITIALIZATION);
    return s == NULL ? fmi3Error : finish(s, me_get_nominals(s, function, "nContinuousStates", nominals, n));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    Slave *s = begin_me(instance, "fmi3GetNumberOfEventIndicators", ANY_MODE);
    if (s == NULL || nEventIndicators == NULL) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    Slave *s = begin_me(instance, "fmi3GetNumberOfContinuousStates", ANY_MODE);
    if (s == NULL || nContinuousStates == NULL) return fmi3Error;
    *nContinuousStates = N_CONTINUOUS_STATES;
    return fmi3OK;
}

#else
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return unsupported(instance, "fmi3EnterEventMode", NO_EVENT_MODE); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

#define NO_MODEL_EXCHANGE "no ModelExchange element"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterContinuousTimeMode", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return unsupported(instance, "fmi3SetTime", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t n)
{
    (void)continuousStates; (void)n;
    return unsupported(instance, "fmi3SetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n)
{
    (void)derivatives; (void)n;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t n)
{
    (void)eventIndicators; (void)n;
    return unsupported(instance, "fmi3GetEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t n)
{
    (void)continuousStates; (void)n;
    return unsupported(instance, "fmi3GetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n)
{
    (void)nominals; (void)n;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates", NO_MODEL_EXCHANGE);
}
#endif
