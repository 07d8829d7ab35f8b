/*
 * fuzzycosim FMU runtime: the FMI 3.0 co-simulation C API over a Python slave class.
 *
 * The entry points of FMI 3.0 over the shared part of the runtime (runtime_core.h:
 * interpreter, instance, logging, values, state; see its header for the interpreter,
 * statuses, threads and logging), for the same slave class as the FMI 2.0 binary.
 *
 * Variables
 *   The slave's scalar value references are those of the FMI 2.0 FMU; an FMI 3.0 array
 *   has the value reference of its first entry and stands for its entries in row-major
 *   order (slave.fmi3_layout() says, per scalar value reference, the size and type of
 *   the variable starting there). A get or set expands the value references into the
 *   scalar ones and checks that every one is a variable of the called type and that
 *   nValues is the number of values they hold; otherwise it returns fmi3Error without
 *   calling the slave. The independent variable `time` has the value reference after
 *   the slave's last: it reads as the time of the last communication point.
 *
 * Co-simulation
 *   No event mode, no intermediate update, no early return: fmi3ExitInitializationMode
 *   enters step mode. A step the slave refuses returns fmi3Discard with the state
 *   untouched (lastSuccessfulTime = currentCommunicationPoint), and with terminateSimulation
 *   when the host tries it again unchanged (see fmi2_runtime.c); a step after which the
 *   slave asks to end the simulation (stop_requested) returns fmi3OK with
 *   terminateSimulation = fmi3True. Functions of other interface types and features
 *   this FMU does not provide return fmi3Error (NULL for the other instantiations).
 *
 * Logging
 *   The logMessage callback receives the message as it is (FMI 3.0 messages are not
 *   format strings); categories as in FMI 2.0 (logStatusError, ..., logAll).
 */
#include "fmi3Functions.h"
#include "runtime_core.h"

static void deliver3(Instance *in, fcs_Status status, const char *category, const char *msg) {
    ((fmi3LogMessageCallback)in->logger)(in->env, (fmi3Status)status, category, msg);
}

/* Read slave.fmi3_layout() (GIL held); 0 with the exception pending or an error logged. */
static int load_layout(Instance *in) {
    PyObject *m = attr(in->slave, "fmi3_layout");
    PyObject *table = m ? py.CallFunctionObjArgs(m, NULL) : NULL;
    if (m) py.DecRef(m);
    if (!table) return 0;
    fcs_ssize_t n = py.SequenceSize(table);
    int ok = n >= 0;
    if (ok && n > 0) {
        in->layout_size = (int *)calloc((size_t)n, sizeof(int));
        in->layout_type = (char *)calloc((size_t)n, 1);
        ok = in->layout_size && in->layout_type;
    }
    for (fcs_ssize_t i = 0; ok && i < n; ++i) {
        PyObject *e = py.SequenceGetItem(table, i);
        PyObject *size = e ? py.SequenceGetItem(e, 0) : NULL;
        PyObject *type = e ? py.SequenceGetItem(e, 1) : NULL;
        const char *t = type ? py.UnicodeAsUTF8AndSize(type, NULL) : NULL;
        long s = size ? py.LongAsLong(size) : -1;
        if (t && s >= 0) {
            in->layout_size[i] = (int)s;
            in->layout_type[i] = t[0]; /* F(loat64), I(nt32), B(oolean), S(tring) */
        } else {
            ok = 0;
        }
        if (size) py.DecRef(size);
        if (type) py.DecRef(type);
        if (e) py.DecRef(e);
    }
    py.DecRef(table);
    if (ok) in->n_layout = (size_t)n;
    return ok;
}

static const char *type_name(char t) {
    switch (t) {
    case 'F': return "Float64";
    case 'I': return "Int32";
    case 'B': return "Boolean";
    case 'S': return "String";
    default: return "unknown";
    }
}

/* The scalar value references of `vr` (type `t`) in in->expanded; the time variable, allowed
 * when `time_ok`, stays as it is. 0 (logged) when a reference is not a variable of type `t` or
 * nValues does not match. */
static int expand(Instance *in, const char *fn, char t, int time_ok, const fmi3ValueReference vr[], size_t nvr,
                  const void *values, size_t nValues, int *has_time) {
    *has_time = 0;
    if ((nvr > 0 && !vr) || (nValues > 0 && !values)) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: null array for %zu value references, %zu values", fn, nvr,
              nValues);
        return 0;
    }
    size_t total = 0;
    for (size_t i = 0; i < nvr; ++i) {
        fmi3ValueReference v = vr[i];
        if (v == in->n_layout) {
            if (!time_ok || t != 'F') {
                emitf(in, FCS_ERROR, "logStatusError", "%s: value reference %u is the independent variable time, "
                      "which can only be read (as Float64)", fn, (unsigned)v);
                return 0;
            }
            *has_time = 1;
            total += 1;
            continue;
        }
        if (v > in->n_layout || in->layout_size[v] == 0) {
            emitf(in, FCS_ERROR, "logStatusError", "%s: value reference %u is not a variable of this FMU", fn,
                  (unsigned)v);
            return 0;
        }
        if (in->layout_type[v] != t) {
            emitf(in, FCS_ERROR, "logStatusError", "%s: value reference %u is a %s variable, not %s", fn,
                  (unsigned)v, type_name(in->layout_type[v]), type_name(t));
            return 0;
        }
        total += (size_t)in->layout_size[v];
    }
    if (total != nValues) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: the %zu value references hold %zu values, not nValues = %zu",
              fn, nvr, total, nValues);
        return 0;
    }
    if (total > in->expanded_cap) {
        fcs_vr *p = (fcs_vr *)realloc(in->expanded, total * sizeof *p);
        if (!p) {
            emitf(in, FCS_ERROR, "logStatusError", "%s: out of memory", fn);
            return 0;
        }
        in->expanded = p;
        in->expanded_cap = total;
    }
    size_t o = 0;
    for (size_t i = 0; i < nvr; ++i) {
        fmi3ValueReference v = vr[i];
        int n = v == in->n_layout ? 1 : in->layout_size[v];
        for (int k = 0; k < n; ++k) in->expanded[o++] = v + (fcs_vr)k;
    }
    return 1;
}

static fmi3Status get3(fmi3Instance c, const char *fn, const char *method, VType type, char t,
                       const fmi3ValueReference vr[], size_t nvr, void *values, size_t nValues) {
    Instance *in = checked(c);
    int has_time;
    if (!in) return fmi3Error;
    if (!expand(in, fn, t, 1, vr, nvr, values, nValues, &has_time)) return fmi3Error;
    if (!has_time) return (fmi3Status)get_values(c, fn, method, type, in->expanded, nValues, values);
    /* time among the references (Float64): read the others, then put the time in its places */
    size_t n = 0;
    double *buf = (double *)malloc((nValues ? nValues : 1) * sizeof(double));
    if (!buf) return fmi3Error;
    for (size_t i = 0; i < nValues; ++i)
        if (in->expanded[i] != in->n_layout) in->expanded[n++] = in->expanded[i];
    fmi3Status st = n ? (fmi3Status)get_values(c, fn, method, type, in->expanded, n, buf) : fmi3OK;
    if (st == fmi3OK) {
        int dummy;
        expand(in, fn, t, 1, vr, nvr, values, nValues, &dummy); /* the full list again */
        for (size_t i = 0, j = 0; i < nValues; ++i)
            ((double *)values)[i] = in->expanded[i] == in->n_layout ? in->last_time : buf[j++];
    }
    free(buf);
    return st;
}

static fmi3Status set3(fmi3Instance c, const char *fn, const char *method, VType type, char t,
                       const fmi3ValueReference vr[], size_t nvr, const void *values, size_t nValues) {
    Instance *in = checked(c);
    int has_time;
    if (!in) return fmi3Error;
    if (!expand(in, fn, t, 0, vr, nvr, values, nValues, &has_time)) return fmi3Error;
    return (fmi3Status)set_values(c, fn, method, type, in->expanded, nValues, values);
}

/* ------------------------------------------------------------------ FMI: common */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return (fmi3Status)core_set_debug_logging(c, loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    const char *name = instanceName ? instanceName : "";
    const char *refuse = eventModeUsed ? "this FMU has no event mode (hasEventMode=\"false\")"
                         : nRequiredIntermediateVariables ? "this FMU provides no intermediate update"
                                                          : NULL;
    if (refuse) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", refuse);
        else fprintf(stderr, "fmi3InstantiateCoSimulation %s: %s\n", name, refuse);
        return NULL;
    }
    Instance *in = core_instantiate("fmi3", "fmi3InstantiateCoSimulation", instanceName, instantiationToken, resourcePath,
                                    visible, loggingOn, deliver3, (void (*)(void))logMessage, instanceEnvironment);
    if (!in) return NULL;
    int gil = py.GILStateEnsure();
    int ok = load_layout(in);
    if (!ok) {
        if (py.ErrOccurred()) report_exception(in, "fmi3InstantiateCoSimulation");
        else emit(in, FCS_ERROR, "logStatusError", "fmi3InstantiateCoSimulation: the slave's fmi3_layout() is invalid");
    }
    py.GILStateRelease(gil);
    if (!ok) {
        core_free(in);
        return NULL;
    }
    return in;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU supports co-simulation only");
    else fprintf(stderr, "fmi3InstantiateModelExchange %s: this FMU supports co-simulation only\n",
                 instanceName ? instanceName : "");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "this FMU supports co-simulation only");
    else fprintf(stderr, "fmi3InstantiateScheduledExecution %s: this FMU supports co-simulation only\n",
                 instanceName ? instanceName : "");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) { core_free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    fcs_Status s = core_setup_experiment(c, "fmi3EnterInitializationMode", toleranceDefined, tolerance, startTime,
                                         stopTimeDefined, stopTime);
    if (s != FCS_OK) return (fmi3Status)s;
    return (fmi3Status)core_call(c, "fmi3EnterInitializationMode", "enter_initialization_mode", FCS_ST_INSTANTIATED,
                                 FCS_ST_INIT);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return (fmi3Status)core_call(c, "fmi3ExitInitializationMode", "exit_initialization_mode", FCS_ST_INIT,
                                 FCS_ST_STEP);
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    return (fmi3Status)core_call(c, "fmi3Terminate", "terminate", FCS_ST_STEP, FCS_ST_TERMINATED);
}

fmi3Status fmi3Reset(fmi3Instance c) {
    fcs_Status s = core_reset(c, "fmi3Reset");
    Instance *in = checked(c);
    if (in) in->stop_reported = 0;
    return (fmi3Status)s;
}

/* a function of a feature this FMU does not provide: fmi3Error, with the reason in the log */
static fmi3Status unsupported(fmi3Instance c, const char *fn, const char *why) {
    Instance *in = checked(c);
    if (in) emitf(in, FCS_ERROR, "logStatusError", "%s: %s", fn, why);
    return fmi3Error;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterEventMode", "this co-simulation FMU has no event mode");
}

/* ------------------------------------------------------------------ FMI: values */
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    return get3(c, "fmi3GetFloat64", "get_real", T_REAL, 'F', vr, nvr, values, nValues);
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues) {
    return get3(c, "fmi3GetInt32", "get_integer", T_INTEGER, 'I', vr, nvr, values, nValues);
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
    return get3(c, "fmi3GetBoolean", "get_boolean", T_BOOL8, 'B', vr, nvr, values, nValues);
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    return get3(c, "fmi3GetString", "get_string", T_STRING, 'S', vr, nvr, (void *)values, nValues);
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues) {
    return set3(c, "fmi3SetFloat64", "set_real", T_REAL, 'F', vr, nvr, values, nValues);
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
    return set3(c, "fmi3SetInt32", "set_integer", T_INTEGER, 'I', vr, nvr, values, nValues);
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean values[],
                          size_t nValues) {
    return set3(c, "fmi3SetBoolean", "set_boolean", T_BOOL8, 'B', vr, nvr, values, nValues);
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    return set3(c, "fmi3SetString", "set_string", T_STRING, 'S', vr, nvr, (const void *)values, nValues);
}

/* types no variable of this FMU has: any value reference is an error (none is also fine) */
#define NO_SUCH_TYPE(Fn, Type, Const)                                                                          \
    fmi3Status Fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, Const Type values[], size_t nValues) { \
        (void)vr, (void)values;                                                                                \
        if (!checked(c)) return fmi3Error;                                                                     \
        if (nvr == 0 && nValues == 0) return fmi3OK;                                                           \
        return unsupported(c, #Fn, "this FMU has no variable of this type");                                   \
    }
NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, )
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, )
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, )
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, )
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, )
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, )
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64, )
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, )
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetInt64, fmi3Int64, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)
#undef NO_SUCH_TYPE

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    return unsupported(c, "fmi3GetBinary", "this FMU has no Binary variable");
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)nvr, (void)valueSizes, (void)values, (void)nValues;
    return unsupported(c, "fmi3SetBinary", "this FMU has no Binary variable");
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    return unsupported(c, "fmi3GetClock", "this FMU has no clock");
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)vr, (void)nvr, (void)values;
    return unsupported(c, "fmi3SetClock", "this FMU has no clock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies", "the dependencies are in modelDescription.xml");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return unsupported(c, "fmi3GetVariableDependencies", "the dependencies are in modelDescription.xml");
}

/* ------------------------------------------------------------------ FMI: state */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    return (fmi3Status)core_get_state(c, "fmi3GetFMUState", FMUState);
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) {
    return (fmi3Status)core_set_state(c, "fmi3SetFMUState", FMUState);
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState) {
    return (fmi3Status)core_free_state(c, "fmi3FreeFMUState", FMUState);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size) {
    return (fmi3Status)core_state_size(c, "fmi3SerializedFMUStateSize", FMUState, size);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size) {
    return (fmi3Status)core_serialize(c, "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", FMUState,
                                      serializedState, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return (fmi3Status)core_deserialize(c, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ------------------------------------------------------------------ FMI: derivatives, configuration, clocks */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return unsupported(c, "fmi3GetDirectionalDerivative", "not provided by this FMU");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return unsupported(c, "fmi3GetAdjointDerivative", "not provided by this FMU");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterConfigurationMode", "this FMU has no structural parameter");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    return unsupported(c, "fmi3ExitConfigurationMode", "this FMU has no structural parameter");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalDecimal", "this FMU has no clock");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalFraction", "this FMU has no clock");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(c, "fmi3GetShiftDecimal", "this FMU has no clock");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3GetShiftFraction", "this FMU has no clock");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return unsupported(c, "fmi3SetIntervalDecimal", "this FMU has no clock");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetIntervalFraction", "this FMU has no clock");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(c, "fmi3SetShiftDecimal", "this FMU has no clock");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetShiftFraction", "this FMU has no clock");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return unsupported(c, "fmi3EvaluateDiscreteStates", "not provided by this FMU");
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(c, "fmi3UpdateDiscreteStates", "this co-simulation FMU has no event mode");
}

/* ------------------------------------------------------------------ FMI: model exchange (not provided) */
#define NOT_ME "this FMU supports co-simulation only"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return unsupported(c, "fmi3EnterContinuousTimeMode", NOT_ME); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(c, "fmi3CompletedIntegratorStep", NOT_ME);
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    return unsupported(c, "fmi3SetTime", NOT_ME);
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(c, "fmi3SetContinuousStates", NOT_ME);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return unsupported(c, "fmi3GetContinuousStateDerivatives", NOT_ME);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return unsupported(c, "fmi3GetEventIndicators", NOT_ME);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(c, "fmi3GetContinuousStates", NOT_ME);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return unsupported(c, "fmi3GetNominalsOfContinuousStates", NOT_ME);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return unsupported(c, "fmi3GetNumberOfEventIndicators", NOT_ME);
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetNumberOfContinuousStates", NOT_ME);
}
#undef NOT_ME

/* ------------------------------------------------------------------ FMI: co-simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return unsupported(c, "fmi3EnterStepMode", "this co-simulation FMU has no event mode: it is in step mode "
                       "after fmi3ExitInitializationMode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return unsupported(c, "fmi3GetOutputDerivatives", "not provided by this FMU (maxOutputDerivativeOrder=\"0\")");
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *in = checked(c);
    if (!in) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    fcs_Status st = core_do_step(c, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (st == FCS_DISCARD && !in->stop_reported) {
        int stop = 0;
        if (core_stop_requested(c, "fmi3DoStep", &stop) == FCS_OK && stop) {
            /* the step was taken; the slave asks to end the simulation here (once: a step
             * refused afterwards, by an importer that went on, is a discard) */
            in->last_time = currentCommunicationPoint + communicationStepSize;
            in->stop_reported = 1;
            if (terminateSimulation) *terminateSimulation = fmi3True;
            st = FCS_OK;
        }
    }
    if (st == FCS_DISCARD && in->cannot_go_on && terminateSimulation) *terminateSimulation = fmi3True;
    if (lastSuccessfulTime) *lastSuccessfulTime = st == FCS_OK ? in->last_time : currentCommunicationPoint;
    return (fmi3Status)st;
}

/* ------------------------------------------------------------------ FMI: scheduled execution (not provided) */
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return unsupported(c, "fmi3ActivateModelPartition", "this FMU supports co-simulation only");
}
