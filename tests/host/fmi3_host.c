/*
 * A non-Python FMI 3.0 co-simulation host: dlopen the FMU's binary, look up every
 * function the FMI 3.0 header declares, instantiate, initialize, step, get and set,
 * save, serialize and restore the state, terminate, free, dlclose, and leave main()
 * normally (exit handlers run).
 *
 * An FMU is named by three arguments: UNZIPDIR MODEL_ID TOKEN (its instantiationToken).
 * Variables are given as VR:N lists (value reference and number of values of an array,
 * 1 for a scalar), comma separated.
 *
 *   fmi3_host run FMU N_STEPS STEP TIME_VR IN OUT [IN_OFFSETS]
 *       N steps with the Float64 inputs IN set (flattened value k gets IN_OFFSETS[k] +
 *       0.01 sin(0.001 step + k)), the outputs OUT read after each; at step N/2 the state
 *       is saved, serialized, stepped 5 times, deserialized, restored and stepped again:
 *       the outputs must repeat bit for bit (then the saved state is restored and the run
 *       goes on from there). Afterwards time (TIME_VR) must read N * STEP. Prints "ok N" and
 *       the final flattened outputs.
 *   fmi3_host bad FMU GOOD_VR GOOD_N
 *       invalid calls on an initialized instance must return fmi3Error and leave it
 *       usable: an unknown value reference, a wrong nValues for GOOD_VR, the wrong type,
 *       a type the FMU has not, event mode, model exchange, a wrong token (and, on another
 *       instance, a step before initialization: fmi3Discard, exit before enter); then 10 good
 *       steps, fmi3Reset, initialization again and 10 steps.
 *
 * Exit status 0 only if every call returned what was expected.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%d] %s %s: %s\n", (int)status, env ? (const char *)env : "?", category ? category : "",
            message ? message : "");
}

/* every function of fmi3Functions.h: a host may look them all up */
static const char *ALL[] = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution", "fmi3FreeInstance", "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode", "fmi3EnterEventMode", "fmi3Terminate", "fmi3Reset", "fmi3GetFloat32",
    "fmi3GetFloat64", "fmi3GetInt8", "fmi3GetUInt8", "fmi3GetInt16", "fmi3GetUInt16", "fmi3GetInt32",
    "fmi3GetUInt32", "fmi3GetInt64", "fmi3GetUInt64", "fmi3GetBoolean", "fmi3GetString", "fmi3GetBinary",
    "fmi3GetClock", "fmi3SetFloat32", "fmi3SetFloat64", "fmi3SetInt8", "fmi3SetUInt8", "fmi3SetInt16",
    "fmi3SetUInt16", "fmi3SetInt32", "fmi3SetUInt32", "fmi3SetInt64", "fmi3SetUInt64", "fmi3SetBoolean",
    "fmi3SetString", "fmi3SetBinary", "fmi3SetClock", "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies", "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode", "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime", "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates", "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode", "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition",
};

typedef struct {
    void *lib;
    const char *token;
    char resources[4200];
    fmi3GetVersionTYPE *get_version;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3InstantiateModelExchangeTYPE *instantiate_me;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3EnterEventModeTYPE *enter_event;
    fmi3SetFloat64TYPE *set_f64;
    fmi3GetFloat64TYPE *get_f64;
    fmi3GetInt32TYPE *get_i32;
    fmi3GetFloat32TYPE *get_f32;
    fmi3DoStepTYPE *do_step;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *state_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3FreeInstanceTYPE *free_instance;
} Fmu;

static int load(Fmu *f, const char *unzip, const char *model_id, const char *token) {
    char lib_path[4096];
    snprintf(lib_path, sizeof lib_path, "%s/binaries/x86_64-linux/%s.so", unzip, model_id);
    snprintf(f->resources, sizeof f->resources, "%s/resources/", unzip);
    f->token = token;
    f->lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "dlopen %s: %s\n", lib_path, dlerror());
        return 0;
    }
    for (size_t i = 0; i < sizeof ALL / sizeof ALL[0]; ++i)
        if (!dlsym(f->lib, ALL[i])) {
            fprintf(stderr, "missing symbol %s\n", ALL[i]);
            return 0;
        }
#define SYM(field, name) *(void **)(&f->field) = dlsym(f->lib, name)
    SYM(get_version, "fmi3GetVersion");
    SYM(instantiate, "fmi3InstantiateCoSimulation");
    SYM(instantiate_me, "fmi3InstantiateModelExchange");
    SYM(enter, "fmi3EnterInitializationMode");
    SYM(exit_init, "fmi3ExitInitializationMode");
    SYM(enter_event, "fmi3EnterEventMode");
    SYM(set_f64, "fmi3SetFloat64");
    SYM(get_f64, "fmi3GetFloat64");
    SYM(get_i32, "fmi3GetInt32");
    SYM(get_f32, "fmi3GetFloat32");
    SYM(do_step, "fmi3DoStep");
    SYM(get_state, "fmi3GetFMUState");
    SYM(set_state, "fmi3SetFMUState");
    SYM(free_state, "fmi3FreeFMUState");
    SYM(state_size, "fmi3SerializedFMUStateSize");
    SYM(serialize, "fmi3SerializeFMUState");
    SYM(deserialize, "fmi3DeserializeFMUState");
    SYM(terminate, "fmi3Terminate");
    SYM(reset, "fmi3Reset");
    SYM(free_instance, "fmi3FreeInstance");
#undef SYM
    if (strcmp(f->get_version(), "3.0") != 0) {
        fprintf(stderr, "fmi3GetVersion returned %s\n", f->get_version());
        return 0;
    }
    return 1;
}

#define CHECK(call, what)                                        \
    do {                                                         \
        fmi3Status st_ = (call);                                 \
        if (st_ != fmi3OK) {                                     \
            fprintf(stderr, "%s returned %d\n", what, (int)st_); \
            return 0;                                            \
        }                                                        \
    } while (0)

#define EXPECT_ERROR(call, what)                                                 \
    do {                                                                         \
        fmi3Status st_ = (call);                                                 \
        if (st_ != fmi3Error) {                                                  \
            fprintf(stderr, "%s returned %d, not fmi3Error\n", what, (int)st_);  \
            return 0;                                                            \
        }                                                                        \
    } while (0)

static fmi3Instance start(Fmu *f, const char *name, double stop) {
    fmi3Instance c = f->instantiate(name, f->token, f->resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                                    (fmi3InstanceEnvironment)name, logger, NULL);
    if (!c) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        return NULL;
    }
    if (f->enter(c, fmi3False, 0.0, 0.0, fmi3True, stop) != fmi3OK || f->exit_init(c) != fmi3OK) {
        fprintf(stderr, "initialization of %s failed\n", name);
        return NULL;
    }
    return c;
}

static int step(Fmu *f, fmi3Instance c, double t, double h) {
    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    fmi3Float64 last = -1.0;
    CHECK(f->do_step(c, t, h, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep");
    if (event || terminate || early || last != t + h) {
        fprintf(stderr, "fmi3DoStep at t = %g: event %d, terminate %d, early return %d, last time %.17g\n", t,
                (int)event, (int)terminate, (int)early, last);
        return 0;
    }
    return 1;
}

/* "vr:n,vr:n" -> value references and the total number of values */
static size_t parse_spec(const char *s, fmi3ValueReference *vr, size_t *nvr, size_t max) {
    size_t total = 0;
    *nvr = 0;
    const char *p = s;
    while (*p && *nvr < max) {
        vr[*nvr] = (fmi3ValueReference)strtoul(p, (char **)&p, 10);
        size_t n = 1;
        if (*p == ':') n = strtoul(p + 1, (char **)&p, 10);
        total += n;
        (*nvr)++;
        if (*p == ',') p++;
    }
    return total;
}

enum { MAXV = 512 };

typedef struct {
    fmi3ValueReference in_vr[MAXV], out_vr[MAXV];
    size_t n_in_vr, n_out_vr, n_in, n_out;
    double offset[MAXV];
} Io;

static int io_step(Fmu *f, fmi3Instance c, const Io *io, int k, double h, double *out) {
    double in[MAXV];
    for (size_t i = 0; i < io->n_in; i++) in[i] = io->offset[i] + 0.01 * sin(0.001 * k + (double)i);
    if (io->n_in_vr) CHECK(f->set_f64(c, io->in_vr, io->n_in_vr, in, io->n_in), "fmi3SetFloat64");
    if (!step(f, c, k * h, h)) return 0;
    if (io->n_out_vr) CHECK(f->get_f64(c, io->out_vr, io->n_out_vr, out, io->n_out), "fmi3GetFloat64");
    return 1;
}

/* save, serialize, step, deserialize, restore, step: the outputs must repeat */
static int state_round_trip(Fmu *f, fmi3Instance c, const Io *io, int k0, double h) {
    fmi3FMUState saved = NULL, restored = NULL;
    size_t size = 0;
    CHECK(f->get_state(c, &saved), "fmi3GetFMUState");
    CHECK(f->state_size(c, saved, &size), "fmi3SerializedFMUStateSize");
    fmi3Byte *bytes = malloc(size ? size : 1);
    if (!bytes) return 0;
    CHECK(f->serialize(c, saved, bytes, size), "fmi3SerializeFMUState");
    static double first[5][MAXV], again[5][MAXV];
    for (int j = 0; j < 5; j++)
        if (!io_step(f, c, io, k0 + j, h, first[j])) return 0;
    CHECK(f->deserialize(c, bytes, size, &restored), "fmi3DeserializeFMUState");
    CHECK(f->set_state(c, restored), "fmi3SetFMUState");
    for (int j = 0; j < 5; j++)
        if (!io_step(f, c, io, k0 + j, h, again[j])) return 0;
    if (memcmp(first, again, sizeof first) != 0) {
        fprintf(stderr, "the outputs after fmi3DeserializeFMUState differ\n");
        return 0;
    }
    /* the saved state too: back to k0 once more */
    CHECK(f->set_state(c, saved), "fmi3SetFMUState");
    for (int j = 0; j < 5; j++)
        if (!io_step(f, c, io, k0 + j, h, again[j])) return 0;
    if (memcmp(first, again, sizeof first) != 0) {
        fprintf(stderr, "the outputs after fmi3SetFMUState differ\n");
        return 0;
    }
    CHECK(f->set_state(c, saved), "fmi3SetFMUState"); /* the run goes on from k0 */
    CHECK(f->free_state(c, &saved), "fmi3FreeFMUState");
    CHECK(f->free_state(c, &restored), "fmi3FreeFMUState");
    free(bytes);
    if (saved || restored) {
        fprintf(stderr, "fmi3FreeFMUState left the pointer set\n");
        return 0;
    }
    return 1;
}

static int cmd_run(char **argv, int argc) {
    Fmu f;
    static Io io;
    if (argc < 8 || !load(&f, argv[0], argv[1], argv[2])) return 0;
    int n_steps = atoi(argv[3]);
    double h = atof(argv[4]);
    fmi3ValueReference time_vr = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    io.n_in = parse_spec(argv[6], io.in_vr, &io.n_in_vr, MAXV);
    io.n_out = parse_spec(argv[7], io.out_vr, &io.n_out_vr, MAXV);
    if (io.n_in > MAXV || io.n_out > MAXV) return 0;
    if (argc >= 9) {
        const char *p = argv[8];
        for (size_t i = 0; i < MAXV && *p; i++) {
            io.offset[i] = strtod(p, (char **)&p);
            if (*p == ',') p++;
        }
    }
    fmi3Instance c = start(&f, "host", n_steps * h);
    if (!c) return 0;
    double out[MAXV];
    for (int k = 0; k < n_steps; k++) {
        if (k == n_steps / 2 && !state_round_trip(&f, c, &io, k, h)) return 0;
        if (!io_step(&f, c, &io, k, h, out)) return 0;
    }
    double t = -1.0;
    CHECK(f.get_f64(c, &time_vr, 1, &t, 1), "fmi3GetFloat64(time)");
    if (fabs(t - n_steps * h) > 1e-9) {
        fprintf(stderr, "time reads %.17g after %d steps\n", t, n_steps);
        return 0;
    }
    printf("ok %d", n_steps);
    for (size_t i = 0; i < io.n_out; i++) printf(" %.17g", out[i]);
    printf("\n");
    CHECK(f.terminate(c), "fmi3Terminate");
    f.free_instance(c);
    if (dlclose(f.lib) != 0) {
        fprintf(stderr, "dlclose: %s\n", dlerror());
        return 0;
    }
    return 1;
}

static int cmd_bad(char **argv, int argc) {
    Fmu f;
    if (argc < 5 || !load(&f, argv[0], argv[1], argv[2])) return 0;
    fmi3ValueReference good = (fmi3ValueReference)strtoul(argv[3], NULL, 10);
    size_t n = strtoul(argv[4], NULL, 10);
    if (f.instantiate_me("me", f.token, f.resources, fmi3False, fmi3True, (fmi3InstanceEnvironment)"me", logger)) {
        fprintf(stderr, "fmi3InstantiateModelExchange returned an instance\n");
        return 0;
    }
    if (f.instantiate("events", f.token, f.resources, fmi3False, fmi3True, fmi3True, fmi3False, NULL, 0,
                      (fmi3InstanceEnvironment) "events", logger, NULL)) {
        fprintf(stderr, "fmi3InstantiateCoSimulation with eventModeUsed returned an instance\n");
        return 0;
    }
    if (f.instantiate("token", "{not-the-token}", f.resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL, 0,
                      (fmi3InstanceEnvironment) "token", logger, NULL)) {
        fprintf(stderr, "fmi3InstantiateCoSimulation with a wrong token returned an instance\n");
        return 0;
    }
    /* out of order (FMI 3.0 calling sequence): a step before initialization is an error and
     * leaves the instance in the error state; after fmi3Reset, exit before enter is one too */
    fmi3Instance early = f.instantiate("early", f.token, f.resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL,
                                       0, (fmi3InstanceEnvironment) "early", logger, NULL);
    if (!early) return 0;
    fmi3Boolean event, terminate, early_return;
    fmi3Float64 last = -1.0;
    fmi3Status st = f.do_step(early, 0.0, 1e-3, fmi3True, &event, &terminate, &early_return, &last);
    if (st != fmi3Error || terminate) {
        fprintf(stderr, "fmi3DoStep before initialization returned %d (last time %g, terminate %d)\n", (int)st, last,
                (int)terminate);
        return 0;
    }
    EXPECT_ERROR(f.exit_init(early), "fmi3ExitInitializationMode in the error state");
    if (f.reset(early) != fmi3OK) {
        fprintf(stderr, "fmi3Reset in the error state failed\n");
        return 0;
    }
    EXPECT_ERROR(f.exit_init(early), "fmi3ExitInitializationMode before fmi3EnterInitializationMode");
    f.free_instance(early);
    fmi3Instance c = start(&f, "bad", 1.0);
    if (!c) return 0;
    double v[1024] = {0};
    fmi3Int32 iv[4] = {0};
    fmi3Float32 fv[4] = {0};
    fmi3ValueReference unknown = 99999;
    if (n + 1 > 1024) return 0;
    EXPECT_ERROR(f.get_f64(c, &unknown, 1, v, 1), "fmi3GetFloat64(unknown value reference)");
    EXPECT_ERROR(f.set_f64(c, &unknown, 1, v, 1), "fmi3SetFloat64(unknown value reference)");
    EXPECT_ERROR(f.get_f64(c, &good, 1, v, n + 1), "fmi3GetFloat64(nValues too large)");
    if (n > 1) EXPECT_ERROR(f.get_f64(c, &good, 1, v, n - 1), "fmi3GetFloat64(nValues too small)");
    if (n > 1) {
        fmi3ValueReference inside = good + 1; /* an array's second entry is no variable */
        EXPECT_ERROR(f.get_f64(c, &inside, 1, v, 1), "fmi3GetFloat64(inside an array)");
    }
    EXPECT_ERROR(f.get_i32(c, &good, 1, iv, n), "fmi3GetInt32(a Float64 variable)");
    EXPECT_ERROR(f.get_f32(c, &good, 1, fv, n), "fmi3GetFloat32");
    EXPECT_ERROR(f.get_f64(c, NULL, 1, v, 1), "fmi3GetFloat64(NULL value references)");
    EXPECT_ERROR(f.enter_event(c), "fmi3EnterEventMode");
    EXPECT_ERROR(f.get_state(c, NULL), "fmi3GetFMUState(NULL)");
    EXPECT_ERROR(f.set_state(c, (fmi3FMUState)v), "fmi3SetFMUState(not a state)");
    CHECK(f.get_f64(c, &good, 1, v, n), "fmi3GetFloat64(good)");
    for (int k = 0; k < 10; k++)
        if (!step(&f, c, k * 1e-3, 1e-3)) return 0;
    /* reset: instantiated again, initialized again, steps from 0 */
    CHECK(f.reset(c), "fmi3Reset");
    CHECK(f.enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode after fmi3Reset");
    CHECK(f.exit_init(c), "fmi3ExitInitializationMode after fmi3Reset");
    for (int k = 0; k < 10; k++)
        if (!step(&f, c, k * 1e-3, 1e-3)) return 0;
    CHECK(f.terminate(c), "fmi3Terminate");
    f.free_instance(c);
    printf("bad ok\n");
    return dlclose(f.lib) == 0;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s run|bad ...\n", argv[0]);
        return 2;
    }
    const char *cmd = argv[1];
    char **rest = argv + 2;
    int n = argc - 2, ok;
    if (!strcmp(cmd, "run")) ok = cmd_run(rest, n);
    else if (!strcmp(cmd, "bad")) ok = cmd_bad(rest, n);
    else {
        fprintf(stderr, "unknown command %s\n", cmd);
        return 2;
    }
    fflush(stdout);
    return ok ? 0 : 4;
}
