/*
 * fuzzycosim FMU runtime: the FMI 2.0 co-simulation C API over a Python slave class.
 *
 * The entry points of FMI 2.0 over the shared part of the runtime (runtime_core.h:
 * interpreter, instance, logging, values, state; see its header for the interpreter,
 * statuses, threads and logging). A slave whose step asks to end the simulation
 * (stop_requested) makes fmi2DoStep return fmi2Discard and
 * fmi2GetBooleanStatus(fmi2Terminated) report true. A refused step (fmi2Discard,
 * lastSuccessfulTime = the step's start) that the host tries again unchanged, from the
 * same state with the same values set, is refused again and fmi2Terminated turns true
 * (with the reason in the log): a host that retries a discarded step, as fmusim and
 * fmpy do, ends the simulation instead of retrying forever.
 */
#include "fmi2Functions.h"
#include "runtime_core.h"

/* FMI 2.0 logger: the message is a printf format for the host, so '%' is escaped */
static void deliver2(Instance *in, fcs_Status status, const char *category, const char *msg) {
    size_t n = strlen(msg), extra = 0;
    for (size_t i = 0; i < n; ++i) extra += msg[i] == '%';
    char *buf = (char *)malloc(n + extra + 1);
    if (!buf) return;
    char *o = buf;
    for (size_t i = 0; i < n; ++i) {
        *o++ = msg[i];
        if (msg[i] == '%') *o++ = '%';
    }
    *o = '\0';
    ((fmi2CallbackLogger)in->logger)(in->env, in->name, (fmi2Status)status, category, buf);
    free(buf);
}

/* ------------------------------------------------------------------ FMI: common */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger log = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    if (!log) { /* FMI 2.0 requires the callback functions and their logger */
        fprintf(stderr, "fmi2Instantiate %s: no callback functions or no logger given; refused\n",
                instanceName ? instanceName : "(no name)");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        const char *name = instanceName ? instanceName : "";
        if (log) log(env, name, fmi2Error, "logStatusError", "%s", "this FMU supports co-simulation only");
        else fprintf(stderr, "fmi2Instantiate %s: this FMU supports co-simulation only\n", name);
        return NULL;
    }
    return core_instantiate("fmi2", "fmi2Instantiate", instanceName, fmuGUID, fmuResourceLocation, visible, loggingOn,
                            deliver2, (void (*)(void))log, env);
}

void fmi2FreeInstance(fmi2Component c) { core_free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    return (fmi2Status)core_set_debug_logging(c, loggingOn, nCategories, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    return (fmi2Status)core_setup_experiment(c, "fmi2SetupExperiment", toleranceDefined, tolerance, startTime,
                                             stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)core_call(c, "fmi2EnterInitializationMode", "enter_initialization_mode", FCS_ST_INSTANTIATED,
                                 FCS_ST_INIT);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)core_call(c, "fmi2ExitInitializationMode", "exit_initialization_mode", FCS_ST_INIT,
                                 FCS_ST_STEP);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    return (fmi2Status)core_call(c, "fmi2Terminate", "terminate", FCS_M_TERMINATE, FCS_ST_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)core_reset(c, "fmi2Reset"); }

/* ------------------------------------------------------------------ FMI: values */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return (fmi2Status)get_values(c, "fmi2GetReal", "get_real", T_REAL, vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return (fmi2Status)get_values(c, "fmi2GetInteger", "get_integer", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return (fmi2Status)get_values(c, "fmi2GetBoolean", "get_boolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return (fmi2Status)get_values(c, "fmi2GetString", "get_string", T_STRING, vr, nvr, (void *)value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return (fmi2Status)set_values(c, "fmi2SetReal", "set_real", T_REAL, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return (fmi2Status)set_values(c, "fmi2SetInteger", "set_integer", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return (fmi2Status)set_values(c, "fmi2SetBoolean", "set_boolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return (fmi2Status)set_values(c, "fmi2SetString", "set_string", T_STRING, vr, nvr, (const void *)value);
}

/* ------------------------------------------------------------------ FMI: state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)core_get_state(c, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return (fmi2Status)core_set_state(c, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)core_free_state(c, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return (fmi2Status)core_state_size(c, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    return (fmi2Status)core_serialize(c, "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", FMUstate,
                                      (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return (fmi2Status)core_deserialize(c, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size,
                                        FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    Instance *in = checked(c);
    if (in) emit(in, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: not provided by this FMU");
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMI: co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    Instance *in = checked(c);
    if (in) emit(in, fmi2Error, "logStatusError", "fmi2SetRealInputDerivatives: the FMU cannot interpolate inputs");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    Instance *in = checked(c);
    if (in) emit(in, fmi2Error, "logStatusError", "fmi2GetRealOutputDerivatives: not provided by this FMU");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    fcs_Status st = core_do_step(c, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
    int stop = 0;
    if (st == FCS_DISCARD && core_stop_requested(c, "fmi2DoStep", &stop) == FCS_OK && stop)
        ((Instance *)c)->state = FCS_ST_STEP_FAILED; /* fmi2Terminated: only terminate (or restore) now */
    return (fmi2Status)st;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *in = checked(c);
    if (in) emit(in, fmi2Error, "logStatusError", "fmi2CancelStep: steps are never asynchronous in this FMU");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *in = checked(c);
    if (!in || !allowed(in, "fmi2GetStatus", FCS_M_STATUS) || !value) return fmi2Error;
    if (s == fmi2DoStepStatus) { /* no asynchronous steps: never pending */
        *value = fmi2OK;
        return fmi2OK;
    }
    emitf(in, fmi2Error, "logStatusError", "fmi2GetStatus: status kind %d has no status value", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *in = checked(c);
    if (!in || !allowed(in, "fmi2GetRealStatus", FCS_M_STATUS) || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = in->last_time;
        return fmi2OK;
    }
    emitf(in, fmi2Error, "logStatusError", "fmi2GetRealStatus: status kind %d has no real value", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *in = checked(c);
    (void)value;
    if (!in || !allowed(in, "fmi2GetIntegerStatus", FCS_M_STATUS)) return fmi2Error;
    if (in) emitf(in, fmi2Error, "logStatusError", "fmi2GetIntegerStatus: status kind %d has no integer value", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *in0 = checked(c);
    if (!in0 || !allowed(in0, "fmi2GetBooleanStatus", FCS_M_STATUS)) return fmi2Error;
    if (s != fmi2Terminated) {
        Instance *in = checked(c);
        if (in) emitf(in, fmi2Error, "logStatusError", "fmi2GetBooleanStatus: status kind %d has no boolean value",
                      (int)s);
        return fmi2Discard;
    }
    int stop = 0;
    /* a slave asks the master to stop by setting stop_requested */
    fmi2Status st = (fmi2Status)core_stop_requested(c, "fmi2GetBooleanStatus", value ? &stop : NULL);
    if (st == fmi2OK) *value = stop || ((Instance *)c)->cannot_go_on ? fmi2True : fmi2False;
    return st;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *in = checked(c);
    if (!in || !allowed(in, "fmi2GetStringStatus", FCS_M_STATUS) || !value) return fmi2Error;
    if (s == fmi2PendingStatus) {
        *value = "";
        return fmi2OK;
    }
    emitf(in, fmi2Error, "logStatusError", "fmi2GetStringStatus: status kind %d has no string value", (int)s);
    return fmi2Discard;
}
