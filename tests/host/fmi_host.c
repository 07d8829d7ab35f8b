/*
 * A non-Python FMI 2.0 co-simulation host, as Dymola, OMSimulator, fmusim or a C++
 * master drives an FMU: dlopen the FMU's binary, instantiate, setup, initialize, step,
 * terminate, free, dlclose, and leave main() normally (exit handlers run).
 *
 * An FMU is named by three arguments: UNZIPDIR MODEL_ID GUID.
 *
 *   fmi_host run FMU N_STEPS STEP IN_VRS OUT_VRS [IN_OFFSETS]
 *       N steps with Real inputs set (input k gets IN_OFFSETS[k] + 0.01 sin(0.001 step + k));
 *       prints "ok N" and the final values of the Real outputs OUT_VRS.
 *   fmi_host reload FMU CYCLES
 *       CYCLES times: dlopen, instantiate, 10 steps, terminate, free, dlclose.
 *   fmi_host error FMU VR VALUE
 *       sets parameter VR to VALUE in initialization mode: fmi2ExitInitializationMode must
 *       return fmi2Error; then frees that instance and runs a new one for 10 steps.
 *   fmi_host multi FMU [FMU ...]
 *       two instances of every FMU alive at once in one process, stepped in turn 100 times.
 *   fmi_host threads FMU [FMU ...]
 *       one host thread per FMU, each with its own instance, 200 steps at the same time.
 *   fmi_host order FMU VR
 *       calls out of FMI 2.0's order (Real VR read before initialization, set up twice, a
 *       second terminate, a set after terminate) and with a NULL instance name, GUID or
 *       callback struct: each must be refused; after a refusal only fmi2Reset (or free)
 *       works, and after fmi2Reset the instance runs again. Prints "order ok".
 *
 *   fmi_host free FMU N_STEPS
 *       instantiate, initialize, N steps, then fmi2FreeInstance without fmi2Terminate (as a
 *       host that abandons a run does) and dlclose. Prints "freed".
 *
 * Exit status 0 only if every call returned what was expected.
 */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    char buf[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message ? message : "", ap);
    va_end(ap);
    fprintf(stderr, "[%d] %s %s: %s\n", (int)status, name ? name : "?", category ? category : "", buf);
}

typedef struct {
    void *lib;
    const char *guid;
    char resources[4200];
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetBooleanStatusTYPE *get_boolean_status;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static int load(Fmu *f, const char *unzip, const char *model_id, const char *guid) {
    char lib_path[4096];
    snprintf(lib_path, sizeof lib_path, "%s/binaries/linux64/%s.so", unzip, model_id);
    snprintf(f->resources, sizeof f->resources, "file://%s/resources/", unzip);
    f->guid = guid;
    f->lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "dlopen %s: %s\n", lib_path, dlerror());
        return 0;
    }
#define SYM(field, name)                                       \
    *(void **)(&f->field) = dlsym(f->lib, name);               \
    if (!f->field) {                                           \
        fprintf(stderr, "missing symbol %s\n", name);          \
        return 0;                                              \
    }
    SYM(instantiate, "fmi2Instantiate");
    SYM(setup, "fmi2SetupExperiment");
    SYM(enter, "fmi2EnterInitializationMode");
    SYM(exit_init, "fmi2ExitInitializationMode");
    SYM(set_real, "fmi2SetReal");
    SYM(get_real, "fmi2GetReal");
    SYM(do_step, "fmi2DoStep");
    SYM(get_boolean_status, "fmi2GetBooleanStatus");
    SYM(terminate, "fmi2Terminate");
    SYM(reset, "fmi2Reset");
    SYM(free_instance, "fmi2FreeInstance");
#undef SYM
    return 1;
}

static int unload(Fmu *f) {
    if (dlclose(f->lib) != 0) {
        fprintf(stderr, "dlclose: %s\n", dlerror());
        return 0;
    }
    return 1;
}

#define CHECK(call, what)                                        \
    do {                                                         \
        fmi2Status st_ = (call);                                 \
        if (st_ != fmi2OK) {                                     \
            fprintf(stderr, "%s returned %d\n", what, (int)st_); \
            return 0;                                            \
        }                                                        \
    } while (0)

static fmi2Component start(Fmu *f, const char *name, double stop) {
    fmi2Component c = f->instantiate(name, fmi2CoSimulation, f->guid, f->resources, &callbacks, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return NULL;
    }
    if (f->setup(c, fmi2False, 0.0, 0.0, fmi2True, stop) != fmi2OK || f->enter(c) != fmi2OK ||
        f->exit_init(c) != fmi2OK) {
        fprintf(stderr, "initialization of %s failed\n", name);
        return NULL;
    }
    return c;
}

static int finish(Fmu *f, fmi2Component c) {
    fmi2Boolean terminated = fmi2True;
    CHECK(f->get_boolean_status(c, fmi2Terminated, &terminated), "fmi2GetBooleanStatus");
    if (terminated) {
        fprintf(stderr, "the FMU asks to terminate after a normal run\n");
        return 0;
    }
    CHECK(f->terminate(c), "fmi2Terminate");
    f->free_instance(c);
    return 1;
}

static int steps(Fmu *f, fmi2Component c, int n, double h) {
    for (int k = 0; k < n; k++) CHECK(f->do_step(c, k * h, h, fmi2True), "fmi2DoStep");
    return 1;
}

static int parse_vrs(const char *s, fmi2ValueReference *out, int max) {
    int n = 0;
    const char *p = s;
    while (*p && n < max) {
        out[n++] = (fmi2ValueReference)strtoul(p, (char **)&p, 10);
        if (*p == ',') p++;
    }
    return n;
}

static int cmd_run(char **argv, int argc) {
    Fmu f;
    if (argc < 7 || !load(&f, argv[0], argv[1], argv[2])) return 0;
    int n_steps = atoi(argv[3]);
    double h = atof(argv[4]);
    fmi2ValueReference in_vr[64], out_vr[64];
    fmi2Real in_val[64], out_val[64];
    int n_in = parse_vrs(argv[5], in_vr, 64);
    int n_out = parse_vrs(argv[6], out_vr, 64);
    double offset[64] = {0};
    if (argc >= 8) {
        const char *p = argv[7];
        for (int i = 0; i < 64 && *p; i++) {
            offset[i] = strtod(p, (char **)&p);
            if (*p == ',') p++;
        }
    }
    fmi2Component c = start(&f, "host", n_steps * h);
    if (!c) return 0;
    for (int k = 0; k < n_steps; k++) {
        for (int i = 0; i < n_in; i++) in_val[i] = offset[i] + 0.01 * sin(0.001 * k + i);
        if (n_in) CHECK(f.set_real(c, in_vr, (size_t)n_in, in_val), "fmi2SetReal");
        CHECK(f.do_step(c, k * h, h, fmi2True), "fmi2DoStep");
        if (n_out) CHECK(f.get_real(c, out_vr, (size_t)n_out, out_val), "fmi2GetReal");
    }
    printf("ok %d", n_steps);
    for (int i = 0; i < n_out; i++) printf(" %.17g", out_val[i]);
    printf("\n");
    return finish(&f, c) && unload(&f);
}

static int cmd_reload(char **argv, int argc) {
    if (argc < 4) return 0;
    int cycles = atoi(argv[3]);
    for (int i = 0; i < cycles; i++) {
        Fmu f;
        if (!load(&f, argv[0], argv[1], argv[2])) return 0;
        fmi2Component c = start(&f, "reload", 1.0);
        if (!c || !steps(&f, c, 10, 1e-3) || !finish(&f, c) || !unload(&f)) {
            fprintf(stderr, "cycle %d failed\n", i);
            return 0;
        }
    }
    printf("reloaded %d\n", cycles);
    return 1;
}

static int cmd_free(char **argv, int argc) {
    if (argc < 4) return 0;
    Fmu f;
    if (!load(&f, argv[0], argv[1], argv[2])) return 0;
    fmi2Component c = start(&f, "free", 1.0);
    if (!c || !steps(&f, c, atoi(argv[3]), 1e-3)) return 0;
    f.free_instance(c);
    if (!unload(&f)) return 0;
    printf("freed\n");
    return 1;
}

static int cmd_error(char **argv, int argc) {
    Fmu f;
    if (argc < 5 || !load(&f, argv[0], argv[1], argv[2])) return 0;
    fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[3], NULL, 10);
    fmi2Real bad = strtod(argv[4], NULL);
    fmi2Component c = f.instantiate("bad", fmi2CoSimulation, f.guid, f.resources, &callbacks, fmi2False, fmi2True);
    if (!c) return 0;
    CHECK(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    CHECK(f.enter(c), "fmi2EnterInitializationMode");
    CHECK(f.set_real(c, &vr, 1, &bad), "fmi2SetReal");
    fmi2Status st = f.exit_init(c);
    if (st != fmi2Error) {
        fprintf(stderr, "fmi2ExitInitializationMode with an invalid parameter returned %d, not fmi2Error\n", (int)st);
        return 0;
    }
    f.free_instance(c);
    fmi2Component good = start(&f, "good", 1.0);
    if (!good || !steps(&f, good, 10, 1e-3) || !finish(&f, good)) return 0;
    printf("error then ok\n");
    return unload(&f);
}

static int cmd_multi(char **argv, int argc) {
    int n = argc / 3;
    Fmu *f = calloc((size_t)n, sizeof(Fmu));
    fmi2Component *c = calloc((size_t)(2 * n), sizeof(fmi2Component));
    if (!f || !c || n == 0) return 0;
    for (int i = 0; i < n; i++) {
        if (!load(&f[i], argv[3 * i], argv[3 * i + 1], argv[3 * i + 2])) return 0;
        for (int j = 0; j < 2; j++) {
            char name[64];
            snprintf(name, sizeof name, "%s_%d", argv[3 * i + 1], j);
            c[2 * i + j] = start(&f[i], name, 1.0);
            if (!c[2 * i + j]) return 0;
        }
    }
    for (int k = 0; k < 100; k++)
        for (int i = 0; i < 2 * n; i++) CHECK(f[i / 2].do_step(c[i], k * 1e-3, 1e-3, fmi2True), "fmi2DoStep");
    for (int i = 0; i < 2 * n; i++)
        if (!finish(&f[i / 2], c[i])) return 0;
    for (int i = 0; i < n; i++)
        if (!unload(&f[i])) return 0;
    printf("multi %d instances of %d FMUs\n", 2 * n, n);
    free(f);
    free(c);
    return 1;
}

typedef struct {
    Fmu f;
    int ok;
    char name[64];
} Job;

static void *thread_main(void *arg) {
    Job *job = (Job *)arg;
    fmi2Component c = start(&job->f, job->name, 1.0);
    job->ok = c && steps(&job->f, c, 200, 1e-3) && finish(&job->f, c);
    return NULL;
}

#define EXPECT(call, want, what)                                                     \
    do {                                                                             \
        fmi2Status st_ = (call);                                                     \
        if (st_ != (want)) {                                                         \
            fprintf(stderr, "%s returned %d, expected %d\n", what, (int)st_, (int)(want)); \
            return 0;                                                                \
        }                                                                            \
    } while (0)

static int cmd_order(char **argv, int argc) {
    Fmu f;
    if (argc < 4 || !load(&f, argv[0], argv[1], argv[2])) return 0;
    fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[3], NULL, 10);
    double v = 0.0;
    if (f.instantiate(NULL, fmi2CoSimulation, f.guid, f.resources, &callbacks, fmi2False, fmi2True) ||
        f.instantiate("noguid", fmi2CoSimulation, NULL, f.resources, &callbacks, fmi2False, fmi2True) ||
        f.instantiate("nocallbacks", fmi2CoSimulation, f.guid, f.resources, NULL, fmi2False, fmi2True)) {
        fprintf(stderr, "an instantiation with a NULL argument returned an instance\n");
        return 0;
    }
    fmi2Component c = f.instantiate("order", fmi2CoSimulation, f.guid, f.resources, &callbacks, fmi2False, fmi2True);
    if (!c) return 0;
    EXPECT(f.get_real(c, &vr, 1, &v), fmi2Error, "fmi2GetReal before initialization");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2Error, "fmi2SetupExperiment in the error state");
    EXPECT(f.do_step(c, 0.0, 1e-3, fmi2True), fmi2Error, "fmi2DoStep in the error state");
    EXPECT(f.reset(c), fmi2OK, "fmi2Reset in the error state");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK, "fmi2SetupExperiment after fmi2Reset");
    EXPECT(f.enter(c), fmi2OK, "fmi2EnterInitializationMode");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2Error, "fmi2SetupExperiment in initialization");
    EXPECT(f.reset(c), fmi2OK, "fmi2Reset");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK, "fmi2SetupExperiment");
    EXPECT(f.enter(c), fmi2OK, "fmi2EnterInitializationMode");
    EXPECT(f.exit_init(c), fmi2OK, "fmi2ExitInitializationMode");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2Error, "fmi2SetupExperiment after initialization");
    EXPECT(f.reset(c), fmi2OK, "fmi2Reset");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK, "fmi2SetupExperiment");
    EXPECT(f.enter(c), fmi2OK, "fmi2EnterInitializationMode");
    EXPECT(f.exit_init(c), fmi2OK, "fmi2ExitInitializationMode");
    if (!steps(&f, c, 10, 1e-3)) return 0;
    EXPECT(f.terminate(c), fmi2OK, "fmi2Terminate");
    EXPECT(f.get_real(c, &vr, 1, &v), fmi2OK, "fmi2GetReal after fmi2Terminate");
    EXPECT(f.set_real(c, &vr, 1, &v), fmi2Error, "fmi2SetReal after fmi2Terminate");
    EXPECT(f.reset(c), fmi2OK, "fmi2Reset");
    EXPECT(f.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), fmi2OK, "fmi2SetupExperiment");
    EXPECT(f.enter(c), fmi2OK, "fmi2EnterInitializationMode");
    EXPECT(f.exit_init(c), fmi2OK, "fmi2ExitInitializationMode");
    EXPECT(f.terminate(c), fmi2OK, "fmi2Terminate");
    EXPECT(f.terminate(c), fmi2Error, "a second fmi2Terminate");
    EXPECT(f.get_real(c, &vr, 1, &v), fmi2Error, "fmi2GetReal in the error state");
    f.free_instance(c);
    if (!unload(&f)) return 0;
    printf("order ok\n");
    return 1;
}

static int cmd_threads(char **argv, int argc) {
    int n = argc / 3;
    Job *jobs = calloc((size_t)n, sizeof(Job));
    pthread_t *tid = calloc((size_t)n, sizeof(pthread_t));
    if (!jobs || !tid || n == 0) return 0;
    for (int i = 0; i < n; i++) {
        if (!load(&jobs[i].f, argv[3 * i], argv[3 * i + 1], argv[3 * i + 2])) return 0;
        snprintf(jobs[i].name, sizeof jobs[i].name, "thread%d", i);
    }
    for (int i = 0; i < n; i++) pthread_create(&tid[i], NULL, thread_main, &jobs[i]);
    int ok = 1;
    for (int i = 0; i < n; i++) {
        pthread_join(tid[i], NULL);
        ok = ok && jobs[i].ok;
    }
    for (int i = 0; i < n; i++) ok = ok && unload(&jobs[i].f);
    if (ok) printf("threads %d\n", n);
    free(jobs);
    free(tid);
    return ok;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s run|reload|error|multi|threads ...\n", argv[0]);
        return 2;
    }
    const char *cmd = argv[1];
    char **rest = argv + 2;
    int n = argc - 2, ok;
    if (!strcmp(cmd, "run")) ok = cmd_run(rest, n);
    else if (!strcmp(cmd, "reload")) ok = cmd_reload(rest, n);
    else if (!strcmp(cmd, "error")) ok = cmd_error(rest, n);
    else if (!strcmp(cmd, "multi")) ok = cmd_multi(rest, n);
    else if (!strcmp(cmd, "threads")) ok = cmd_threads(rest, n);
    else if (!strcmp(cmd, "order")) ok = cmd_order(rest, n);
    else if (!strcmp(cmd, "free")) ok = cmd_free(rest, n);
    else {
        fprintf(stderr, "unknown command %s\n", cmd);
        return 2;
    }
    fflush(stdout);
    return ok ? 0 : 4;
}
