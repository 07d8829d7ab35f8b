/*
 * A minimal non-Python FMI 2.0 co-simulation host, as Dymola, OMSimulator or a C++
 * master drives an FMU: dlopen the FMU's binary, instantiate, setup, initialize, run
 * N steps with inputs set, read outputs, terminate, free.
 *
 * usage: fmi_host LIBPYTHON UNZIPDIR MODEL_ID GUID N_STEPS STEP IN_VRS OUT_VRS [IN_OFFSETS]
 *   LIBPYTHON  shared libpython to preload with RTLD_GLOBAL (pythonfmu's wrapper embeds
 *              the interpreter but does not link libpython), or "-" to skip
 *   IN_VRS     comma-separated value references of Real inputs ("" for none); input k
 *              gets IN_OFFSETS[k] + 0.01 * sin(0.001 * step + k)
 *   IN_OFFSETS optional comma-separated constant parts of the inputs (default 0)
 *   OUT_VRS    comma-separated value references of Real outputs printed at the end
 * Prints "ok STEPS" and the final output values; exit status 0 only if every call
 * returned fmi2OK.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    fprintf(stderr, "[%d] %s %s: %s\n", (int)status, name ? name : "?", category ? category : "",
            message ? message : "");
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing symbol %s\n", name);
        exit(3);
    }
    return f;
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

#define CHECK(call, what)                                        \
    do {                                                         \
        fmi2Status st_ = (call);                                 \
        if (st_ != fmi2OK) {                                     \
            fprintf(stderr, "%s returned %d\n", what, (int)st_); \
            fflush(NULL);                                        \
            _exit(4);                                            \
        }                                                        \
    } while (0)

int main(int argc, char **argv) {
    if (argc != 9 && argc != 10) {
        fprintf(stderr, "usage: %s LIBPYTHON UNZIPDIR MODEL_ID GUID N_STEPS STEP IN_VRS OUT_VRS [IN_OFFSETS]\n", argv[0]);
        return 2;
    }
    if (strcmp(argv[1], "-") != 0 && !dlopen(argv[1], RTLD_NOW | RTLD_GLOBAL)) {
        fprintf(stderr, "cannot preload %s: %s\n", argv[1], dlerror());
        return 3;
    }
    char lib_path[4096], resources[4200];
    snprintf(lib_path, sizeof lib_path, "%s/binaries/linux64/%s.so", argv[2], argv[3]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[2]);
    void *lib = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen %s: %s\n", lib_path, dlerror());
        return 3;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)sym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)sym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = (fmi2ExitInitializationModeTYPE *)sym(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)sym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)sym(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)sym(lib, "fmi2DoStep");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)sym(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)sym(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("host", fmi2CoSimulation, argv[4], resources, &cb, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        fflush(NULL);
        _exit(4);
    }
    int n_steps = atoi(argv[5]);
    double h = atof(argv[6]);
    fmi2ValueReference in_vr[64], out_vr[64];
    fmi2Real in_val[64], out_val[64];
    int n_in = parse_vrs(argv[7], in_vr, 64);
    int n_out = parse_vrs(argv[8], out_vr, 64);
    double offset[64] = {0};
    if (argc == 10) {
        const char *p = argv[9];
        for (int i = 0; i < 64 && *p; i++) {
            offset[i] = strtod(p, (char **)&p);
            if (*p == ',') p++;
        }
    }
    CHECK(setup(c, fmi2False, 0.0, 0.0, fmi2True, n_steps * h), "fmi2SetupExperiment");
    CHECK(enter(c), "fmi2EnterInitializationMode");
    CHECK(exit_init(c), "fmi2ExitInitializationMode");
    for (int k = 0; k < n_steps; k++) {
        for (int i = 0; i < n_in; i++) in_val[i] = offset[i] + 0.01 * sin(0.001 * k + i);
        if (n_in) CHECK(set_real(c, in_vr, (size_t)n_in, in_val), "fmi2SetReal");
        CHECK(do_step(c, k * h, h, fmi2True), "fmi2DoStep");
        if (n_out) CHECK(get_real(c, out_vr, (size_t)n_out, out_val), "fmi2GetReal");
    }
    printf("ok %d", n_steps);
    for (int i = 0; i < n_out; i++) printf(" %.17g", out_val[i]);
    printf("\n");
    fflush(stdout);
    CHECK(terminate(c), "fmi2Terminate");
    free_instance(c);
    /* pythonfmu 0.7's wrapper destroys its static interpreter state twice at exit
     * (a C++ static destructor, then the library destructor finalizePythonInterpreter
     * assigning to the destroyed shared_ptr): a normal exit may abort with heap
     * corruption after all work is done. End without running exit handlers. */
    fflush(NULL);
    _exit(0);
}
