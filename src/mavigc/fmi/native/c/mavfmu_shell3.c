/* mavfmu_shell3.c: the FMI 3.0 basic co-simulation API of every mav-igc native FMU.
 *
 * The same model code and the same generic shell as the FMI 2.0 build (mavfmu_shell.c,
 * included below with MAV_FMI3 defined: state machine, variable checks, step checks,
 * logging, errors, FMU state); this file adds the FMI 3.0 entry points and says the
 * FMI 3.0 words in the messages. Variables: Real -> Float64, Integer -> Int32, Boolean,
 * String, all scalars (nValues = nvr), value references as in the FMI 2.0 build.
 *
 * Rules, as the FMI 2.0 shell enforces them, with the FMI 3.0 statuses and states:
 *
 *  - the co-simulation state machine without event mode (hasEventMode = false):
 *    Instantiated -> fmi3EnterInitializationMode (start time) -> Initialization Mode ->
 *    fmi3ExitInitializationMode -> Step Mode (fmi3DoStep ...) -> fmi3Terminate ->
 *    Terminated; fmi3Reset returns to Instantiated;
 *  - a refused call and a failed computation return fmi3Error with one log line naming
 *    the instance, the call, the variable and the rule; nothing is applied or computed;
 *    the instance is then in state Terminated (FMI 3.0: "If any function called in super
 *    state FMU State Setable returns fmi3Error, the FMU enters state Terminated"), where
 *    it answers fmi3Get* (for debugging), fmi3SetFMUState (to a state saved before),
 *    fmi3FreeFMUState, fmi3Reset, fmi3FreeInstance and fmi3SetDebugLogging; fmi3GetFMUState
 *    of such an instance is refused (a failed instance is no state to come back to);
 *  - fmi3Fatal only when memory runs out; then only fmi3FreeInstance;
 *  - what this FMU does not have (event mode, clocks, model exchange, scheduled
 *    execution, structural parameters, directional and adjoint derivatives, output
 *    derivatives, variable dependencies, intermediate update, the other variable types)
 *    is refused with fmi3Error and a message, never OK; every function of the FMI 3.0
 *    API is exported (hosts such as fmpy load them all).
 *
 * Logging: messages of status fmi3Error and fmi3Fatal always reach the host's
 * logMessage (FMI 3.0: "If a function does not return fmi3OK, it must provide the reason
 * by calling logMessage"); the others only with loggingOn and their category enabled.
 * A '#' in a message is doubled (FMI 3.0: '#' is the escape of #<valueReference>#).
 */

/* ------------------------------------------------------------------ the API's words */
#define MAV_API "fmi3"
#define MAV_STATE_NAME_LIST                                                               \
    "Instantiated", "Initialization Mode", "Step Mode", "Terminated",                     \
        "Terminated (after fmi3Error)", "Fatal"
#define MAV_TYPE_NAME_LIST "Float64", "Int32", "Boolean", "String"
/* types no variable of ours has: their get/set calls are refused (codes 4, 5, ...) */
enum { MAV_FLOAT32 = 4, MAV_INT8, MAV_UINT8, MAV_INT16, MAV_UINT16, MAV_UINT32, MAV_INT64,
       MAV_UINT64, MAV_BINARY, MAV_CLOCK };
#define MAV_OTHER_TYPE_NAMES                                                              \
    "Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64", "Binary",  \
        "Clock"
#define RULE_STATES "FMI 3.0 co-simulation state machine, without event mode"
#define RULE_SET "FMI 3.0: fmi3Set{VariableType} is allowed"
#define RULE_STEP "FMI 3.0 fmi3DoStep"
#define REFUSED_IN_ERROR                                                                   \
    "refused: the instance is in state Terminated since '%s' (FMI 3.0: after fmi3Error "   \
    "the FMU is in state Terminated); it allows only fmi3Get*, fmi3SetFMUState, fmi3Reset " \
    "and fmi3FreeInstance"
#define MAV_TXT_FATAL "%s: out of memory; the instance is in state Fatal (only " \
    "fmi3FreeInstance)"
#define MAV_TXT_VR_RULE "FMI 3.0, fmi3Get/Set{VariableType}"
#define MAV_TXT_EXIT_INIT "fmi3ExitInitializationMode"
#define MAV_TXT_STEP_CALL "fmi3DoStep(t=%s s, dt=%s s)"
#define MAV_TXT_STEP_NOW_ERROR "fmi3Error: the instance is now in state Terminated; " \
    "fmi3SetFMUState to a saved state, fmi3Reset or fmi3FreeInstance"
#define MAV_TXT_STEP_IN_ERROR "the instance is in state Terminated since '%s'; call " \
    "fmi3Reset, or fmi3SetFMUState to a saved state"
#define MAV_TXT_STEP_STATE "called in state %s; fmi3DoStep is allowed only in Step Mode, " \
    "after fmi3ExitInitializationMode and before fmi3Terminate (%s)"
#define MAV_TXT_STEP_ZERO "communicationStepSize must be finite and > 0 (" RULE_STEP ")"
#define MAV_TXT_STEP_KEEP "(canHandleVariableCommunicationStepSize = false)"
#define MAV_TXT_STEP_PERIOD "(canHandleVariableCommunicationStepSize = false; " \
    "fixedInternalStepSize)"
#define MAV_TXT_STATE_OVERWRITE "(FMI 3.0 fmi3GetFMUState: a non-NULL state is overwritten)"
#define MAV_TXT_GET_STATE "fmi3GetFMUState"
#define MAV_STEP_STATE_NAME "Step Mode"
/* FMI 3.0's independent variable `time`: value reference after every declared one
 * (fmi.native.modeldesc3.time_value_reference), a Float64 the host may get, never set */
#define MAV_INDEPENDENT_VR ((MavValueReference)MAV_N_VARS)

/* the host's logMessage (not printf-style): '#' doubled */
static void mav_emit(MavInstance *m, MavStatus status, int category, const char *text);
static void mav_emit_text(MavInstance *m, MavStatus status, int category, const char *text);
#define MAV_LOG_TEXT(m, status, category, text) mav_emit_text((m), (status), (category), (text))

#include "mavfmu_shell.c"

static void mav_emit_text(MavInstance *m, MavStatus status, int category, const char *text) {
    size_t n = 0, k, j = 0;
    char *esc;
    if (!m->logger) return;
    for (k = 0; text[k]; ++k) n += text[k] == '#' ? 2 : 1;
    esc = (char *)malloc(n + 1);
    if (!esc) {
        m->logger(m->env, status, MAV_CATEGORY_NAMES[category],
                  "(a message was lost: out of memory)");
        return;
    }
    for (k = 0; text[k]; ++k) {
        esc[j++] = text[k];
        if (text[k] == '#') esc[j++] = '#';
    }
    esc[j] = '\0';
    m->logger(m->env, status, MAV_CATEGORY_NAMES[category], esc);
    free(esc);
}

static void mav_emit(MavInstance *m, MavStatus status, int category, const char *text) {
    if (status < MAV_ERR && !mav_wants(m, category)) return;
    mav_emit_text(m, status, category, text);
}

/* ================================================================== the FMI 3.0 API */
/* ------------------------------------------------------------------ common */
FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    BEGIN("fmi3SetDebugLogging", ALL_BUT_FATAL)
    (void)st_;
    return mav_debug_logging(m, "fmi3SetDebugLogging", loggingOn ? 1 : 0, nCategories,
                             categories);
}

/* an instantiation that cannot be: one line to logMessage (if any), NULL */
static fmi3Instance mav_no_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                    const char *fmt, ...) {
    va_list ap;
    char *text;
    if (!log) return NULL;
    va_start(ap, fmt);
    text = mav_vformat(fmt, ap);
    va_end(ap);
    log(env, fmi3Error, "logStatusError", text ? text : "fmi3Instantiate failed");
    free(text);
    return NULL;
}

static int mav_blank(const char *s) {
    for (; *s; ++s)
        if (!(*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r' || *s == '\v' || *s == '\f'))
            return 0;
    return 1;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    MavInstance *m;
    const char *name = instanceName ? instanceName : "";
    (void)visible;
    (void)earlyReturnAllowed; /* fmi3DoStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instanceName || mav_blank(instanceName))
        return mav_no_instance(instanceEnvironment, logMessage,
                               "%s fmi3InstantiateCoSimulation: instanceName must have at "
                               "least one character that is not a white space (FMI 3.0)",
                               MAV_MODEL_NAME);
    if (!instantiationToken || strcmp(instantiationToken, MAV_GUID) != 0)
        return mav_no_instance(instanceEnvironment, logMessage,
                               "%s '%s' fmi3InstantiateCoSimulation: instantiationToken '%s' "
                               "is not this binary's '%s': the modelDescription.xml and the "
                               "binary are from different builds", MAV_MODEL_NAME, name,
                               instantiationToken ? instantiationToken : "(NULL)", MAV_GUID);
    if (eventModeUsed)
        return mav_no_instance(instanceEnvironment, logMessage,
                               "%s '%s' fmi3InstantiateCoSimulation: eventModeUsed = true, "
                               "but this FMU has no event mode (hasEventMode = false; FMI "
                               "3.0: the FMU must raise an error)", MAV_MODEL_NAME, name);
    if (nRequiredIntermediateVariables > 0)
        return mav_no_instance(instanceEnvironment, logMessage,
                               "%s '%s' fmi3InstantiateCoSimulation: %zu required "
                               "intermediate variables, but no variable of this FMU has "
                               "intermediateUpdate = true", MAV_MODEL_NAME, name,
                               nRequiredIntermediateVariables);
    m = mav_new_instance(instanceName, resourcePath, loggingOn ? 1 : 0);
    if (!m) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Fatal, "logStatusFatal",
                       "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    m->logger = logMessage;
    m->env = instanceEnvironment;
    mav_trace(m, "fmi3InstantiateCoSimulation(instantiationToken %s, resourcePath %s)",
              instantiationToken, resourcePath ? resourcePath : "(NULL)");
    return m;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    return mav_no_instance(instanceEnvironment, logMessage,
                           "%s '%s' fmi3InstantiateModelExchange: this FMU implements basic "
                           "co-simulation only (no <ModelExchange> in its modelDescription)",
                           MAV_MODEL_NAME, instanceName ? instanceName : "");
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return mav_no_instance(instanceEnvironment, logMessage,
                           "%s '%s' fmi3InstantiateScheduledExecution: this FMU implements "
                           "basic co-simulation only (no <ScheduledExecution> in its "
                           "modelDescription)", MAV_MODEL_NAME, instanceName ? instanceName : "");
}

FMI3_Export void fmi3FreeInstance(fmi3Instance c) {
    MavInstance *m = mav_of(c);
    if (!m) return; /* NULL: ignored (FMI 3.0) */
    mav_trace(m, "fmi3FreeInstance()");
    mav_free_instance(m);
}

/* ------------------------------------------------------------------ initialisation */
FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined,
                                                   fmi3Float64 stopTime) {
    char a[40];
    BEGIN("fmi3EnterInitializationMode", MAV_BIT(MAV_INSTANTIATED))
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (mav_wants(m, MAV_LOG_CALLS))
        mav_trace(m, "fmi3EnterInitializationMode(startTime=%s)", mav_repr(startTime, a));
    if (!isfinite(startTime))
        return mav_refuse(m, "fmi3EnterInitializationMode", "startTime = %s s is not finite",
                          mav_repr(startTime, a));
    m->t0 = startTime;
    m->setup_done = 1;
    mav_enter_initialization(m);
    return st_;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    BEGIN("fmi3ExitInitializationMode", MAV_BIT(MAV_INITIALIZATION))
    (void)st_;
    mav_trace(m, "fmi3ExitInitializationMode()");
    return mav_exit_initialization(m, "fmi3ExitInitializationMode");
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance c) {
    BEGIN("fmi3Terminate", MAV_BIT(MAV_STEP))
    mav_trace(m, "fmi3Terminate()");
    m->state = MAV_TERMINATED;
    return st_;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance c) {
    BEGIN("fmi3Reset", ALL_BUT_FATAL)
    (void)st_;
    mav_trace(m, "fmi3Reset()");
    return mav_reset(m, "fmi3Reset");
}

/* a function of a feature this FMU does not have: fmi3Error with the reason */
#define NOT_HERE(FN, WHY)                                                                  \
    {                                                                                      \
        BEGIN(#FN, NOT_ERROR)                                                              \
        (void)st_;                                                                         \
        return mav_refuse(m, #FN, "refused: " WHY);                                        \
    }

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance c)
    NOT_HERE(fmi3EnterEventMode, "this FMU has no event mode (hasEventMode = false; it was "
                                 "instantiated with eventModeUsed = false)")

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
    NOT_HERE(fmi3EnterConfigurationMode, "this FMU has no structural parameters")

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
    NOT_HERE(fmi3ExitConfigurationMode, "this FMU has no structural parameters (and is "
                                        "never in Configuration Mode)")

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c)
    NOT_HERE(fmi3EvaluateDiscreteStates, "this FMU has no event mode and no clocks")

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c,
                                                fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined,
                                                fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    NOT_HERE(fmi3UpdateDiscreteStates, "this FMU has no event mode")
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance c)
    NOT_HERE(fmi3EnterStepMode, "this FMU has no event mode: fmi3ExitInitializationMode "
                                "enters Step Mode")

/* ------------------------------------------------------------------ get / set */
#define NVALUES_OK(FN, NVR, NVALUES)                                                       \
    if ((NVALUES) != (NVR))                                                                \
        return mav_refuse(m, #FN, "nValues = %zu, but the %zu variables are scalars, so "  \
                                  "nValues must be %zu (FMI 3.0: the number of values of " \
                                  "all the variables)", (size_t)(NVALUES), (size_t)(NVR),  \
                          (size_t)(NVR));

#define GETTER3(FN, CTYPE, TYPE, STORE, CONV)                                                \
    FMI3_Export fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,   \
                              CTYPE value[], size_t nValues) {                             \
        size_t k;                                                                          \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        mav_refresh(m);                                                                    \
        if (!mav_check_vrs(m, #FN, vr, nvr, TYPE, 0, &st_)) return st_;                    \
        NVALUES_OK(FN, nvr, nValues)                                                       \
        if (nvr > 0 && !value) return mav_refuse(m, #FN, "the value array is NULL");      \
        for (k = 0; k < nvr; ++k) value[k] = CONV(m->STORE[MAV_VARS[vr[k]].slot]);          \
        return fmi3OK;                                                                     \
    }
#define AS_IS(x) (x)
#define TO_BOOL(x) ((x) != MAV_FALSE ? fmi3True : fmi3False)
/* Float64: the declared Reals and `time` (the start time until the first step, then where
 * the last step ended) */
FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                      fmi3Float64 value[], size_t nValues) {
    size_t k;
    BEGIN("fmi3GetFloat64", ALL_BUT_FATAL)
    mav_trace(m, "fmi3GetFloat64(nvr=%zu)", nvr);
    mav_refresh(m);
    if (!mav_check_vrs(m, "fmi3GetFloat64", vr, nvr, MAV_REAL, 0, &st_)) return st_;
    NVALUES_OK(fmi3GetFloat64, nvr, nValues)
    if (nvr > 0 && !value) return mav_refuse(m, "fmi3GetFloat64", "the value array is NULL");
    for (k = 0; k < nvr; ++k)
        value[k] = vr[k] == MAV_INDEPENDENT_VR
                       ? (m->state == MAV_INSTANTIATED || m->state == MAV_INITIALIZATION
                              ? m->t0 : m->t_next)
                       : m->r[MAV_VARS[vr[k]].slot];
    return fmi3OK;
}
GETTER3(fmi3GetInt32, fmi3Int32, MAV_INTEGER, i, AS_IS)
GETTER3(fmi3GetBoolean, fmi3Boolean, MAV_BOOLEAN, b, TO_BOOL)
GETTER3(fmi3GetString, fmi3String, MAV_STRING, s, AS_IS)

#define SETTER3(FN, CTYPE, TYPE, STORE, CONV)                                                \
    FMI3_Export fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,   \
                              const CTYPE value[], size_t nValues) {                       \
        size_t k;                                                                          \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        if (!mav_check_vrs(m, #FN, vr, nvr, TYPE, 1, &st_)) return st_;                    \
        NVALUES_OK(FN, nvr, nValues)                                                       \
        if (nvr > 0 && !value) return mav_refuse(m, #FN, "the value array is NULL");      \
        for (k = 0; k < nvr; ++k) m->STORE[MAV_VARS[vr[k]].slot] = CONV(value[k]);          \
        if (m->state == MAV_INITIALIZATION) m->stale = 1; /* the outputs follow (get) */   \
        return fmi3OK;                                                                     \
    }
#define FROM_BOOL(x) ((x) ? MAV_TRUE : MAV_FALSE)
SETTER3(fmi3SetFloat64, fmi3Float64, MAV_REAL, r, AS_IS)
SETTER3(fmi3SetInt32, fmi3Int32, MAV_INTEGER, i, AS_IS)
SETTER3(fmi3SetBoolean, fmi3Boolean, MAV_BOOLEAN, b, FROM_BOOL)

FMI3_Export fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[],
                                     size_t nvr, const fmi3String value[], size_t nValues) {
    BEGIN("fmi3SetString", ALL_BUT_FATAL)
    mav_trace(m, "fmi3SetString(nvr=%zu)", nvr);
    if (!mav_check_vrs(m, "fmi3SetString", vr, nvr, MAV_STRING, 1, &st_)) return st_;
    NVALUES_OK(fmi3SetString, nvr, nValues)
    return mav_set_strings(m, "fmi3SetString", vr, nvr, value);
}

/* a type no variable here has: nvr = 0 is OK, any value reference is refused by name
 * (the value arguments are never touched) */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#define OTHER3(FN, SET, CODE, ...)                                                           \
    FMI3_Export fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,   \
                              __VA_ARGS__) {                                               \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        if (!mav_check_vrs(m, #FN, vr, nvr, CODE, SET, &st_)) return st_;                  \
        return st_;                                                                        \
    }
OTHER3(fmi3GetFloat32, 0, MAV_FLOAT32, fmi3Float32 value[], size_t nValues)
OTHER3(fmi3GetInt8, 0, MAV_INT8, fmi3Int8 value[], size_t nValues)
OTHER3(fmi3GetUInt8, 0, MAV_UINT8, fmi3UInt8 value[], size_t nValues)
OTHER3(fmi3GetInt16, 0, MAV_INT16, fmi3Int16 value[], size_t nValues)
OTHER3(fmi3GetUInt16, 0, MAV_UINT16, fmi3UInt16 value[], size_t nValues)
OTHER3(fmi3GetUInt32, 0, MAV_UINT32, fmi3UInt32 value[], size_t nValues)
OTHER3(fmi3GetInt64, 0, MAV_INT64, fmi3Int64 value[], size_t nValues)
OTHER3(fmi3GetUInt64, 0, MAV_UINT64, fmi3UInt64 value[], size_t nValues)
OTHER3(fmi3GetBinary, 0, MAV_BINARY, size_t valueSizes[], fmi3Binary value[], size_t nValues)
OTHER3(fmi3GetClock, 0, MAV_CLOCK, fmi3Clock value[])
OTHER3(fmi3SetFloat32, 1, MAV_FLOAT32, const fmi3Float32 value[], size_t nValues)
OTHER3(fmi3SetInt8, 1, MAV_INT8, const fmi3Int8 value[], size_t nValues)
OTHER3(fmi3SetUInt8, 1, MAV_UINT8, const fmi3UInt8 value[], size_t nValues)
OTHER3(fmi3SetInt16, 1, MAV_INT16, const fmi3Int16 value[], size_t nValues)
OTHER3(fmi3SetUInt16, 1, MAV_UINT16, const fmi3UInt16 value[], size_t nValues)
OTHER3(fmi3SetUInt32, 1, MAV_UINT32, const fmi3UInt32 value[], size_t nValues)
OTHER3(fmi3SetInt64, 1, MAV_INT64, const fmi3Int64 value[], size_t nValues)
OTHER3(fmi3SetUInt64, 1, MAV_UINT64, const fmi3UInt64 value[], size_t nValues)
OTHER3(fmi3SetBinary, 1, MAV_BINARY, const size_t valueSizes[], const fmi3Binary value[],
       size_t nValues)
OTHER3(fmi3SetClock, 1, MAV_CLOCK, const fmi3Clock value[])

/* clock intervals and shifts: no clocks here (any value reference is unknown or not a
 * clock) */
#define CLOCK3(FN, SET, ...)                                                                 \
    FMI3_Export fmi3Status FN(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,   \
                              __VA_ARGS__) {                                               \
        BEGIN(#FN, ALL_BUT_FATAL)                                                          \
        mav_trace(m, #FN "(nvr=%zu)", nvr);                                                \
        if (!mav_check_vrs(m, #FN, vr, nvr, MAV_CLOCK, SET, &st_)) return st_;             \
        return st_;                                                                        \
    }
CLOCK3(fmi3GetIntervalDecimal, 0, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
CLOCK3(fmi3GetIntervalFraction, 0, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
       fmi3IntervalQualifier qualifiers[])
CLOCK3(fmi3GetShiftDecimal, 0, fmi3Float64 shifts[])
CLOCK3(fmi3GetShiftFraction, 0, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
CLOCK3(fmi3SetIntervalDecimal, 1, const fmi3Float64 intervals[])
CLOCK3(fmi3SetIntervalFraction, 1, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
CLOCK3(fmi3SetShiftDecimal, 1, const fmi3Float64 shifts[])
CLOCK3(fmi3SetShiftFraction, 1, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c,
                                                           fmi3ValueReference valueReference,
                                                           size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    NOT_HERE(fmi3GetNumberOfVariableDependencies,
             "no run-time dependency information (the modelDescription's ModelStructure "
             "says it: no output depends directly on an input)")
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(
    fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
    fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
    fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    NOT_HERE(fmi3GetVariableDependencies,
             "no run-time dependency information (the modelDescription's ModelStructure "
             "says it: no output depends directly on an input)")
}

#define DERIVATIVE_ARGS                                                                    \
    fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,                 \
        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],       \
        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity
#define DERIVATIVE_UNUSED                                                                  \
    (void)unknowns;                                                                        \
    (void)nUnknowns;                                                                       \
    (void)knowns;                                                                          \
    (void)nKnowns;                                                                         \
    (void)seed;                                                                            \
    (void)nSeed;                                                                           \
    (void)sensitivity;                                                                     \
    (void)nSensitivity;

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(DERIVATIVE_ARGS) {
    DERIVATIVE_UNUSED
    NOT_HERE(fmi3GetDirectionalDerivative, "providesDirectionalDerivatives = false")
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(DERIVATIVE_ARGS) {
    DERIVATIVE_UNUSED
    NOT_HERE(fmi3GetAdjointDerivative, "providesAdjointDerivatives = false")
}

/* ------------------------------------------------------------------ stepping */
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded,
                                  fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                                  fmi3Float64 *lastSuccessfulTime) {
    MavInstance *m = mav_of(c);
    MavStatus st;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!m) return fmi3Error;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return mav_step_refused(m, currentCommunicationPoint, communicationStepSize,
                                "eventHandlingNeeded, terminateSimulation, earlyReturn and "
                                "lastSuccessfulTime must point to where fmi3DoStep writes "
                                "its answers (one of them is NULL)");
    st = mav_do_step(m, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False; /* no event mode */
    *terminateSimulation = fmi3False; /* the FMU never asks to end the simulation */
    *earlyReturn = fmi3False;         /* never returns early */
    *lastSuccessfulTime = m->t_next;  /* where the last successful step ended */
    return st;
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[],
                                                size_t nvr, const fmi3Int32 order[],
                                                fmi3Float64 value[], size_t nValues) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    (void)nValues;
    NOT_HERE(fmi3GetOutputDerivatives, "maxOutputDerivativeOrder = 0 (no output derivatives)")
}

/* ------------------------------------------------------------------ not this interface */
/* Model Exchange and Scheduled Execution: no such instance can be made here (their
 * fmi3Instantiate* return NULL), so any instance is a co-simulation one; exported because
 * FMI 3.0 hosts (fmpy) load the whole API */
#define NOT_CS(FN, KIND)                                                                   \
    NOT_HERE(FN, "this is a co-simulation instance; " #FN " belongs to " KIND)
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
    NOT_CS(fmi3EnterContinuousTimeMode, "Model Exchange")
FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c,
                                                   fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode,
                                                   fmi3Boolean *terminateSimulation)
    NOT_CS(fmi3CompletedIntegratorStep, "Model Exchange")
FMI3_Export fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
    NOT_CS(fmi3SetTime, "Model Exchange")
FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance c,
                                               const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates)
    NOT_CS(fmi3SetContinuousStates, "Model Exchange")
FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c,
                                                         fmi3Float64 derivatives[],
                                                         size_t nContinuousStates)
    NOT_CS(fmi3GetContinuousStateDerivatives, "Model Exchange")
FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[],
                                              size_t nEventIndicators)
    NOT_CS(fmi3GetEventIndicators, "Model Exchange")
FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance c,
                                               fmi3Float64 continuousStates[],
                                               size_t nContinuousStates)
    NOT_CS(fmi3GetContinuousStates, "Model Exchange")
FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[],
                                                         size_t nContinuousStates)
    NOT_CS(fmi3GetNominalsOfContinuousStates, "Model Exchange")
FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c,
                                                      size_t *nEventIndicators)
    NOT_CS(fmi3GetNumberOfEventIndicators, "Model Exchange")
FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c,
                                                       size_t *nContinuousStates)
    NOT_CS(fmi3GetNumberOfContinuousStates, "Model Exchange")
FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance c,
                                                  fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime)
    NOT_CS(fmi3ActivateModelPartition, "Scheduled Execution")
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

/* ------------------------------------------------------------------ FMU state */
FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    BEGIN("fmi3GetFMUState", NOT_ERROR)
    (void)st_;
    return mav_state_get(m, "fmi3GetFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    BEGIN("fmi3SetFMUState", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_set(m, "fmi3SetFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    MavInstance *m = mav_of(c);
    if (!m) return fmi3Error;
    return mav_state_free(m, "fmi3FreeFMUState", FMUState);
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState,
                                                  size_t *size) {
    BEGIN("fmi3SerializedFMUStateSize", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_size(m, "fmi3SerializedFMUStateSize", FMUState, size);
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState,
                                             fmi3Byte serializedState[], size_t size) {
    BEGIN("fmi3SerializeFMUState", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_serialize(m, "fmi3SerializeFMUState", FMUState,
                               (unsigned char *)serializedState, size,
                               "fmi3SerializedFMUStateSize");
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance c,
                                               const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *FMUState) {
    BEGIN("fmi3DeserializeFMUState", ALL_BUT_FATAL)
    (void)st_;
    return mav_state_deserialize(m, "fmi3DeserializeFMUState",
                                 (const unsigned char *)serializedState, size, FMUState);
}
