/* Typed3: a test FMU (FMI 3.0 co-simulation, C) with arrays and the FMI 3.0 types the
 * orchestrator maps onto its value vector.
 *
 *   vr  name     type         shape  causality  meaning
 *   0   gain     Float64             parameter  y[i] = gain * count + sum_j K[i,j] u[j]
 *   1   u        Float64      [2]    input
 *   2   y        Float64      [2]    output
 *   3   count    Int32               output     steps taken (+ increment each step)
 *   4   increment Int32              input      added to count at each step (default 1)
 *   5   odd      Boolean             output     count is odd
 *   6   enable   Boolean             input      no counting while false
 *   7   label    String              parameter  any text
 *   8   parity   String              output     "odd" or "even"
 *   9   stop_at  Int32               parameter  ask to terminate when count reaches it (0: never)
 *   10  mode     Enumeration         parameter  1 = up, 2 = down
 *   11  clock    Float64             output     the FMU's own time
 *   12  K        Float64      [2,2]  parameter  row-major, identity by default
 *   13  time     Float64             independent
 *
 * The wide variant (``build_typed3(..., wide=True)``, the same library) also declares:
 *
 *   14  big      Int64               parameter  any value (read back exactly)
 *   15  ubig     UInt64              parameter  any value (read back exactly)
 *   16  blob     Binary              output     the bytes of label
 *   17  blob_in  Binary              input      up to 255 bytes, kept
 *
 * No FMU state support. Once count reaches stop_at, fmi3DoStep returns fmi3OK with
 * terminateSimulation = true. The other FMI 3.0 functions are generated stubs
 * (stubs.c, fmi3Error).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

#define TOKEN "{5b1f3e0c-typed3-fmi3-test}"

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    fmi3Float64 gain, u[2], y[2], time, K[4];
    fmi3Int32 count, increment, stop_at;
    fmi3Int64 mode, big;
    fmi3UInt64 ubig;
    fmi3Byte blob_in[256];
    size_t blob_in_size;
    fmi3Boolean odd, enable, terminated;
    char label[256];
} Typed3;

static void note(Typed3 *t, fmi3Status s, const char *msg) {
    if (t->log) t->log(t->env, s, "log", msg);
}

static void outputs(Typed3 *t) {
    for (int i = 0; i < 2; i++)
        t->y[i] = t->gain * (fmi3Float64)t->count + t->K[2 * i] * t->u[0] + t->K[2 * i + 1] * t->u[1];
    t->odd = (t->count % 2) != 0;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean early,
                                         const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback upd) {
    (void)name; (void)res; (void)visible; (void)logging; (void)eventMode; (void)early; (void)req; (void)nreq;
    (void)upd;
    if (!token || strcmp(token, TOKEN) != 0) return NULL;
    Typed3 *t = calloc(1, sizeof(Typed3));
    if (!t) return NULL;
    t->env = env; t->log = log;
    t->gain = 1.0; t->increment = 1; t->mode = 1; t->enable = fmi3True;
    t->K[0] = 1.0; t->K[3] = 1.0;
    strcpy(t->label, "typed3");
    return t;
}
void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean sd, fmi3Float64 stop) {
    (void)td; (void)tol; (void)sd; (void)stop;
    ((Typed3 *)c)->time = start;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Typed3 *t = c;
    char msg[300];
    snprintf(msg, sizeof msg, "label '%s', mode %d", t->label, (int)t->mode);
    note(t, fmi3OK, msg);
    outputs(t);
    return fmi3OK;
}
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { (void)c; return fmi3Error; }

/* the values of value reference vr, or NULL; *n is set to their number */
static fmi3Float64 *floats(Typed3 *t, fmi3ValueReference vr, size_t *n) {
    switch (vr) {
    case 0: *n = 1; return &t->gain;
    case 1: *n = 2; return t->u;
    case 2: *n = 2; return t->y;
    case 11: case 13: *n = 1; return &t->time;
    case 12: *n = 4; return t->K;
    default: return NULL;
    }
}
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[], size_t nv) {
    size_t k = 0, n;
    for (size_t i = 0; i < nvr; i++) {
        fmi3Float64 *p = floats(c, vr[i], &n);
        if (!p || k + n > nv) return fmi3Error;
        memcpy(v + k, p, n * sizeof *p);
        k += n;
    }
    return k == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 v[],
                          size_t nv) {
    size_t k = 0, n;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 2 || vr[i] == 11 || vr[i] == 13) return fmi3Error; /* outputs, time */
        fmi3Float64 *p = floats(c, vr[i], &n);
        if (!p || k + n > nv) return fmi3Error;
        memcpy(p, v + k, n * sizeof *p);
        k += n;
    }
    outputs(c);
    return k == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 3) v[i] = t->count;
        else if (vr[i] == 4) v[i] = t->increment;
        else if (vr[i] == 9) v[i] = t->stop_at;
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 4) t->increment = v[i];
        else if (vr[i] == 9) t->stop_at = v[i];
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int64 v[], size_t nv) {
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 10) v[i] = ((Typed3 *)c)->mode;
        else if (vr[i] == 14) v[i] = ((Typed3 *)c)->big;
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int64 v[], size_t nv) {
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 14) ((Typed3 *)c)->big = v[i];
        else if (vr[i] != 10 || (v[i] != 1 && v[i] != 2)) return fmi3Error;
        else ((Typed3 *)c)->mode = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 v[], size_t nv) {
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 15) return fmi3Error;
        v[i] = ((Typed3 *)c)->ubig;
    }
    return fmi3OK;
}
fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 v[],
                         size_t nv) {
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 15) return fmi3Error;
        ((Typed3 *)c)->ubig = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 16) { v[i] = (fmi3Binary)t->label; sizes[i] = strlen(t->label); }
        else if (vr[i] == 17) { v[i] = t->blob_in; sizes[i] = t->blob_in_size; }
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 17 || sizes[i] >= sizeof t->blob_in) return fmi3Error;
        memcpy(t->blob_in, v[i], sizes[i]);
        t->blob_in_size = sizes[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 5) v[i] = t->odd;
        else if (vr[i] == 6) v[i] = t->enable;
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean v[],
                          size_t nv) {
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 6) return fmi3Error;
        ((Typed3 *)c)->enable = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String v[], size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 7) v[i] = t->label;
        else if (vr[i] == 8) v[i] = t->odd ? "odd" : "even";
        else return fmi3Error;
    }
    return fmi3OK;
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String v[],
                         size_t nv) {
    Typed3 *t = c;
    if (nv != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 7 || !v[i]) return fmi3Error;
        strncpy(t->label, v[i], sizeof t->label - 1);
        t->label[sizeof t->label - 1] = 0;
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t0, fmi3Float64 h, fmi3Boolean noPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    (void)noPrior;
    Typed3 *t = c;
    *event = fmi3False; *early = fmi3False; *terminate = fmi3False;
    if (t->terminated) return fmi3Error;
    if (t->enable) t->count += (t->mode == 1 ? 1 : -1) * t->increment;
    t->time = t0 + h;
    *last = t->time;
    outputs(t);
    if (t->stop_at != 0 && t->count >= t->stop_at) {
        t->terminated = fmi3True;
        *terminate = fmi3True;
        note(t, fmi3OK, "count reached stop_at: asking to terminate");
    }
    return fmi3OK;
}
