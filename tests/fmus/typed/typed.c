/* Typed: a test FMU (FMI 2.0 co-simulation, C) with a variable of every FMI 2.0 type.
 *
 *   vr  name        type         causality  meaning
 *   0   gain        Real         parameter  y = gain * count
 *   1   y           Real         output
 *   2   u           Real         input      added to y
 *   3   clock       Real         output     the FMU's own time (start time, then end of each step)
 *   0   count       Integer      output     steps taken (+ increment each step)
 *   1   increment   Integer      input      added to count at each step (default 1)
 *   2   stop_at     Integer      parameter  ask to terminate when count reaches it (0: never)
 *   3   mode        Enumeration  parameter  1 = up, 2 = down (count changes by -increment)
 *   0   odd         Boolean      output     count is odd
 *   1   enable      Boolean      input      no counting while false
 *   0   label       String       parameter  any text (echoed in the log at initialization)
 *   1   parity      String       output     "odd" or "even" (count)
 *   2   tag         String       input      any text
 *   3   heard       String       output     the tag input, as set
 *
 * No FMU state support (canGetAndSetFMUstate="false"). Steps are discarded with
 * fmi2Terminated true once count reaches stop_at.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    fmi2CallbackFunctions cb;
    fmi2String name;
    fmi2Real gain, y, u, time;
    fmi2Integer count, increment, stop_at, mode;
    fmi2Boolean odd, enable, terminated;
    char label[256];
    char tag[256];
} Typed;

static void logf_(Typed *t, fmi2Status s, const char *msg) {
    if (t->cb.logger) t->cb.logger(t->cb.componentEnvironment, t->name, s, "log", "%s", msg);
}

static void outputs(Typed *t) {
    t->y = t->gain * (fmi2Real)t->count + t->u;
    t->odd = (t->count % 2) != 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, "{8c4e810f-3df3-4a00-8276-176fa3c9f000}") != 0) return NULL;
    Typed *t = calloc(1, sizeof(Typed));
    if (!t) return NULL;
    t->cb = *cb;
    t->name = name;
    t->gain = 1.0; t->increment = 1; t->mode = 1; t->enable = fmi2True;
    strcpy(t->label, "typed");
    return t;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real start, fmi2Boolean sd,
                               fmi2Real stop) {
    (void)td; (void)tol; (void)sd; (void)stop; ((Typed *)c)->time = start; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Typed *t = c;
    char msg[300];
    snprintf(msg, sizeof msg, "label '%s', mode %d", t->label, (int)t->mode);
    logf_(t, fmi2OK, msg);
    outputs(t);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = t->gain; break;
        case 1: v[i] = t->y; break;
        case 2: v[i] = t->u; break;
        case 3: v[i] = t->time; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) t->gain = v[i];
        else if (vr[i] == 2) t->u = v[i];
        else return fmi2Error;
    }
    outputs(t);
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = t->count; break;
        case 1: v[i] = t->increment; break;
        case 2: v[i] = t->stop_at; break;
        case 3: v[i] = t->mode; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 1: t->increment = v[i]; break;
        case 2: t->stop_at = v[i]; break;
        case 3:
            if (v[i] != 1 && v[i] != 2) { logf_(t, fmi2Error, "mode must be 1 (up) or 2 (down)"); return fmi2Error; }
            t->mode = v[i];
            break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = t->odd;
        else if (vr[i] == 1) v[i] = t->enable;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) t->enable = v[i] ? fmi2True : fmi2False;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = t->label;
        else if (vr[i] == 1) v[i] = t->odd ? "odd" : "even";
        else if (vr[i] == 2 || vr[i] == 3) v[i] = t->tag;
        else return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Typed *t = c;
    for (size_t i = 0; i < n; i++) {
        char *dst = vr[i] == 0 ? t->label : vr[i] == 2 ? t->tag : NULL;
        if (!dst || !v[i]) return fmi2Error;
        strncpy(dst, v[i], 255);
        dst[255] = 0;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t0, fmi2Real h, fmi2Boolean noPrior) {
    (void)noPrior;
    Typed *t = c;
    if (t->terminated) return fmi2Error;
    if (t->enable) t->count += (t->mode == 1 ? 1 : -1) * t->increment;
    t->time = t0 + h;
    outputs(t);
    if (t->stop_at != 0 && t->count >= t->stop_at) {
        t->terminated = fmi2True;
        logf_(t, fmi2OK, "count reached stop_at: asking to terminate");
        return fmi2Discard;
    }
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Typed *)c)->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Discard;
    *v = ((Typed *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }

/* not supported: FMU state, derivatives */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                       const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                        fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error;
}
