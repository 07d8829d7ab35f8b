/*
 * The master's fixed-step loop in C, for FMI 2.0 co-simulation FMUs connected by Real
 * variables only (fuzzycosim.orchestrator.execution uses it when every component qualifies,
 * and falls back to its Python loop otherwise; both make the same FMI calls in the same
 * order with the same arguments, so the results are equal bit for bit).
 *
 * Per base step and due component (Gauss-Seidel: in order, each one's inputs gathered from
 * the value vector as it stands; Jacobi: every input gathered from a snapshot taken before
 * the step, then every step, then every output):
 *
 *     u[i] = v[src[i]]                   (plain), or  u[i] = v[src[i]] * factor[i] + offset[i]
 *     u[i] = mask[i] ? override[i] : u[i];  u[i] += bias[i]       (manipulated inputs)
 *     fmi2SetReal(u); fmi2DoStep(t, h, fmi2True); fmi2GetReal(y); v[out[j]] = y[j]
 *
 * with t = (start_ns + n h_ns) / 1e9 (integer nanoseconds, as the Python loop computes it).
 * The loop stops at the first call that returns more than fmi2Warning and reports which
 * (component, call, status): the Python side raises, or, for a step an FMU refuses because
 * it asks to end the simulation, finishes the step as its own loop would.
 *
 * The module holds no Python objects between calls: a plan is a capsule of plain C arrays
 * whose pointers the caller keeps alive (ctypes buffers and numpy arrays of the execution).
 * It is called with the GIL held, so an FMU that calls back into Python (a logger callback,
 * or an FMU whose model runs in this interpreter) finds it without a thread switch.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef int (*SetRealFn)(void *, const unsigned int *, size_t, const double *);
typedef int (*GetRealFn)(void *, const unsigned int *, size_t, double *);
typedef int (*DoStepFn)(void *, double, double, int);

typedef struct {
    void *handle;
    SetRealFn set_real;
    GetRealFn get_real;
    DoStepFn do_step;
    double h;
    Py_ssize_t n_in;
    const unsigned int *vr_in;
    double *buf_in;
    const int64_t *src;
    const double *factor, *offset;
    int plain;
    int manipulated;
    const double *override_value;
    const uint8_t *mask;
    const double *bias;
    Py_ssize_t n_out;
    const unsigned int *vr_out;
    double *buf_out;
    const int64_t *out_slot;
    Py_ssize_t n_cold; /* the Real outputs no connection uses: read when someone looks */
    const unsigned int *vr_cold;
    double *buf_cold;
    const int64_t *cold_slot;
} Comp;

typedef struct {
    Py_ssize_t n_comps;
    Comp *comps;
    Py_ssize_t period;
    Py_ssize_t *first; /* period + 1: due[first[k]:first[k+1]] are step k's components */
    Py_ssize_t *due;
} Plan;

static const char *CAPSULE = "fuzzycosim.stepper.plan";

static void plan_free(Plan *p) {
    if (!p) return;
    free(p->comps);
    free(p->first);
    free(p->due);
    free(p);
}

static void capsule_destructor(PyObject *capsule) { plan_free((Plan *)PyCapsule_GetPointer(capsule, CAPSULE)); }

static void *as_pointer(PyObject *o) { return o == Py_None ? NULL : PyLong_AsVoidPtr(o); }

/* one component: a tuple of 24 items, see make_plan's docstring */
static int read_comp(PyObject *t, Comp *c) {
    if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) != 24) {
        PyErr_SetString(PyExc_TypeError, "a component is a tuple of 24 items");
        return -1;
    }
#define ITEM(k) PyTuple_GET_ITEM(t, k)
    c->handle = as_pointer(ITEM(0));
    c->set_real = (SetRealFn)as_pointer(ITEM(1));
    c->get_real = (GetRealFn)as_pointer(ITEM(2));
    c->do_step = (DoStepFn)as_pointer(ITEM(3));
    c->h = PyFloat_AsDouble(ITEM(4));
    c->n_in = PyLong_AsSsize_t(ITEM(5));
    c->vr_in = as_pointer(ITEM(6));
    c->buf_in = as_pointer(ITEM(7));
    c->src = as_pointer(ITEM(8));
    c->factor = as_pointer(ITEM(9));
    c->offset = as_pointer(ITEM(10));
    c->plain = PyObject_IsTrue(ITEM(11));
    c->manipulated = PyObject_IsTrue(ITEM(12));
    c->override_value = as_pointer(ITEM(13));
    c->mask = as_pointer(ITEM(14));
    c->bias = as_pointer(ITEM(15));
    c->n_out = PyLong_AsSsize_t(ITEM(16));
    c->vr_out = as_pointer(ITEM(17));
    c->buf_out = as_pointer(ITEM(18));
    c->out_slot = as_pointer(ITEM(19));
    c->n_cold = PyLong_AsSsize_t(ITEM(20));
    c->vr_cold = as_pointer(ITEM(21));
    c->buf_cold = as_pointer(ITEM(22));
    c->cold_slot = as_pointer(ITEM(23));
#undef ITEM
    if (PyErr_Occurred()) return -1;
    if (!c->handle || !c->do_step || (c->n_in > 0 && (!c->set_real || !c->vr_in || !c->buf_in || !c->src)) ||
        (c->n_in > 0 && !c->plain && (!c->factor || !c->offset)) ||
        (c->n_in > 0 && c->manipulated && (!c->override_value || !c->mask || !c->bias)) ||
        (c->n_out > 0 && (!c->get_real || !c->vr_out || !c->buf_out || !c->out_slot)) ||
        (c->n_cold > 0 && (!c->get_real || !c->vr_cold || !c->buf_cold || !c->cold_slot)) || c->n_in < 0 ||
        c->n_out < 0 || c->n_cold < 0) {
        PyErr_SetString(PyExc_ValueError, "a component lacks a pointer its ports need");
        return -1;
    }
    return 0;
}

static PyObject *make_plan(PyObject *self, PyObject *args) {
    PyObject *comps, *schedule;
    (void)self;
    if (!PyArg_ParseTuple(args, "O!O!", &PyList_Type, &comps, &PyList_Type, &schedule)) return NULL;
    Plan *p = calloc(1, sizeof(Plan));
    if (!p) return PyErr_NoMemory();
    p->n_comps = PyList_GET_SIZE(comps);
    p->period = PyList_GET_SIZE(schedule);
    if (p->period < 1) {
        plan_free(p);
        PyErr_SetString(PyExc_ValueError, "the schedule needs at least one step");
        return NULL;
    }
    p->comps = calloc((size_t)(p->n_comps ? p->n_comps : 1), sizeof(Comp));
    p->first = calloc((size_t)p->period + 1, sizeof(Py_ssize_t));
    if (!p->comps || !p->first) {
        plan_free(p);
        return PyErr_NoMemory();
    }
    for (Py_ssize_t i = 0; i < p->n_comps; ++i) {
        if (read_comp(PyList_GET_ITEM(comps, i), &p->comps[i]) < 0) {
            plan_free(p);
            return NULL;
        }
    }
    Py_ssize_t total = 0;
    for (Py_ssize_t k = 0; k < p->period; ++k) {
        PyObject *due = PyList_GET_ITEM(schedule, k);
        if (!PyList_Check(due)) {
            plan_free(p);
            PyErr_SetString(PyExc_TypeError, "each schedule entry is a list of component indices");
            return NULL;
        }
        total += PyList_GET_SIZE(due);
    }
    p->due = calloc((size_t)(total ? total : 1), sizeof(Py_ssize_t));
    if (!p->due) {
        plan_free(p);
        return PyErr_NoMemory();
    }
    Py_ssize_t j = 0;
    for (Py_ssize_t k = 0; k < p->period; ++k) {
        PyObject *due = PyList_GET_ITEM(schedule, k);
        p->first[k] = j;
        for (Py_ssize_t m = 0; m < PyList_GET_SIZE(due); ++m) {
            Py_ssize_t idx = PyLong_AsSsize_t(PyList_GET_ITEM(due, m));
            if (idx < 0 || idx >= p->n_comps) {
                plan_free(p);
                if (!PyErr_Occurred()) PyErr_SetString(PyExc_IndexError, "schedule names an unknown component");
                return NULL;
            }
            p->due[j++] = idx;
        }
    }
    p->first[p->period] = j;
    PyObject *capsule = PyCapsule_New(p, CAPSULE, capsule_destructor);
    if (!capsule) plan_free(p);
    return capsule;
}

static void gather(const Comp *c, const double *v) {
    double *u = c->buf_in;
    for (Py_ssize_t i = 0; i < c->n_in; ++i) u[i] = v[c->src[i]];
    if (!c->plain) {
        for (Py_ssize_t i = 0; i < c->n_in; ++i) u[i] *= c->factor[i];
        for (Py_ssize_t i = 0; i < c->n_in; ++i) u[i] += c->offset[i];
    }
    if (c->manipulated) {
        for (Py_ssize_t i = 0; i < c->n_in; ++i) {
            if (c->mask[i]) u[i] = c->override_value[i];
            u[i] += c->bias[i];
        }
    }
}

enum { CALL_SET = 0, CALL_STEP = 1, CALL_GET = 2 };

/* fmi2SetReal of the component's inputs, gathered from v (fmi2OK when it has none) */
static int set_inputs(const Comp *c, const double *v) {
    if (c->n_in <= 0) return 0;
    gather(c, v);
    return c->set_real(c->handle, c->vr_in, (size_t)c->n_in, c->buf_in);
}

/* fmi2GetReal of n values into buf, then v[slot[j]] = buf[j] (fmi2OK when n is 0) */
static int get_into(const Comp *c, Py_ssize_t n, const unsigned int *vr, double *buf, const int64_t *slot,
                    double *v) {
    if (n <= 0) return 0;
    int st = c->get_real(c->handle, vr, (size_t)n, buf);
    if (st > 1) return st;
    for (Py_ssize_t j = 0; j < n; ++j) v[slot[j]] = buf[j];
    return st;
}

static int put_outputs(const Comp *c, double *v) {
    return get_into(c, c->n_out, c->vr_out, c->buf_out, c->out_slot, v);
}

#define FAIL(pos, call, status) return Py_BuildValue("(nnii)", done, (Py_ssize_t)(pos), (int)(call), (int)(status))

static PyObject *run(PyObject *self, PyObject *args) {
    PyObject *capsule, *values_o, *snapshot_o;
    long long start_ns, h_ns, n0;
    Py_ssize_t n_steps;
    int jacobi;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOOLLLnp", &capsule, &values_o, &snapshot_o, &start_ns, &h_ns, &n0, &n_steps,
                          &jacobi))
        return NULL;
    Plan *p = PyCapsule_GetPointer(capsule, CAPSULE);
    if (!p) return NULL;
    double *v = as_pointer(values_o);
    double *snap = as_pointer(snapshot_o);
    if (PyErr_Occurred()) return NULL;
    if (!v || (jacobi && !snap)) {
        PyErr_SetString(PyExc_ValueError, "null value vector");
        return NULL;
    }
    size_t n_values = 0; /* the snapshot's length: the largest slot any input reads, plus one */
    if (jacobi) {
        for (Py_ssize_t i = 0; i < p->n_comps; ++i)
            for (Py_ssize_t k = 0; k < p->comps[i].n_in; ++k)
                if ((size_t)p->comps[i].src[k] + 1 > n_values) n_values = (size_t)p->comps[i].src[k] + 1;
    }
    Py_ssize_t done = 0;
    for (; done < n_steps; ++done) {
        long long n = n0 + done;
        double t = (double)(start_ns + n * h_ns) / 1e9;
        Py_ssize_t k = (Py_ssize_t)(n % p->period);
        const Py_ssize_t *due = p->due + p->first[k];
        Py_ssize_t nd = p->first[k + 1] - p->first[k];
        if (!jacobi) {
            for (Py_ssize_t m = 0; m < nd; ++m) {
                const Comp *c = &p->comps[due[m]];
                int st = set_inputs(c, v);
                if (st > 1) FAIL(m, CALL_SET, st);
                st = c->do_step(c->handle, t, c->h, 1);
                if (st > 1) FAIL(m, CALL_STEP, st);
                st = put_outputs(c, v);
                if (st > 1) FAIL(m, CALL_GET, st);
            }
        } else {
            if (n_values) memcpy(snap, v, n_values * sizeof(double));
            for (Py_ssize_t m = 0; m < nd; ++m) {
                int st = set_inputs(&p->comps[due[m]], snap);
                if (st > 1) FAIL(m, CALL_SET, st);
            }
            for (Py_ssize_t m = 0; m < nd; ++m) {
                const Comp *c = &p->comps[due[m]];
                int st = c->do_step(c->handle, t, c->h, 1);
                if (st > 1) FAIL(m, CALL_STEP, st);
            }
            for (Py_ssize_t m = 0; m < nd; ++m) {
                int st = put_outputs(&p->comps[due[m]], v);
                if (st > 1) FAIL(m, CALL_GET, st);
            }
        }
    }
    return Py_BuildValue("(nnii)", done, (Py_ssize_t)-1, 0, 0);
}

static PyObject *read_cold(PyObject *self, PyObject *args) {
    PyObject *capsule, *values_o, *indices;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOO!", &capsule, &values_o, &PyList_Type, &indices)) return NULL;
    Plan *p = PyCapsule_GetPointer(capsule, CAPSULE);
    if (!p) return NULL;
    double *v = as_pointer(values_o);
    if (PyErr_Occurred()) return NULL;
    if (!v) {
        PyErr_SetString(PyExc_ValueError, "null value vector");
        return NULL;
    }
    for (Py_ssize_t m = 0; m < PyList_GET_SIZE(indices); ++m) {
        Py_ssize_t i = PyLong_AsSsize_t(PyList_GET_ITEM(indices, m));
        if (i < 0 || i >= p->n_comps) {
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_IndexError, "unknown component");
            return NULL;
        }
        const Comp *c = &p->comps[i];
        int st = get_into(c, c->n_cold, c->vr_cold, c->buf_cold, c->cold_slot, v);
        if (st > 1) return Py_BuildValue("(ni)", m, st);
    }
    return Py_BuildValue("(ni)", (Py_ssize_t)-1, 0);
}

/* ------------------------------------------------------------------ the logger proxy
 * FMI 2.0's logger takes a printf format and its arguments, which ctypes cannot pass to
 * Python: the master hands foreign FMUs this variadic function, which formats the message
 * and calls the Python logger (set once with fcs_set_log_target) with the complete text.
 * fmpy's proxy formats whatever it gets; a message with a %n conversion (a write through
 * an argument pointer, which a careless FMU that passes its text as the format does not
 * supply) is passed on unformatted here instead, so a log line cannot write memory. */
#include <stdarg.h>
#include <stdio.h>

#if defined(_WIN32)
#define FCS_EXPORT __declspec(dllexport)
#else
#define FCS_EXPORT __attribute__((visibility("default")))
#endif

typedef void (*fcs_log_fn)(void *, const char *, int, const char *, const char *);
static fcs_log_fn fcs_log_target = NULL;

FCS_EXPORT void fcs_set_log_target(fcs_log_fn target) { fcs_log_target = target; }

/* 1 if the format has a %n conversion (flags, width, precision and length skipped) */
FCS_EXPORT int fcs_format_writes(const char *f) {
    for (; f && *f; f++) {
        if (*f != '%') continue;
        f++;
        if (*f == '%') continue;
        while (*f && strchr("-+ #0'123456789.*$hlLqjztI", *f)) f++;
        if (*f == 'n') return 1;
        if (!*f) break;
    }
    return 0;
}

FCS_EXPORT void fcs_logger_proxy(void *env, const char *name, int status, const char *category,
                                 const char *message, ...) {
    char buffer[8192];
    if (!fcs_log_target) return;
    if (!message) message = "";
    if (fcs_format_writes(message)) {
        snprintf(buffer, sizeof buffer, "%s [not formatted: a printf format with %%n]", message);
    } else {
        va_list args;
        va_start(args, message);
        vsnprintf(buffer, sizeof buffer, message, args);
        va_end(args);
    }
    fcs_log_target(env, name, status, category, buffer);
}

static PyMethodDef methods[] = {
    {"make_plan", make_plan, METH_VARARGS,
     "make_plan(components, schedule) -> plan\n\n"
     "components: list of tuples (handle, fmi2SetReal, fmi2GetReal, fmi2DoStep, h, n_in, vr_in, buf_in, "
     "src, factor, offset, plain, manipulated, override, mask, bias, n_out, vr_out, buf_out, out_slot, "
     "n_cold, vr_cold, buf_cold, cold_slot), "
     "pointers as integers (None for an unused one); schedule: per step of the period, the indices of the "
     "due components in stepping order."},
    {"run", run, METH_VARARGS,
     "run(plan, values, snapshot, start_ns, h_ns, n0, n_steps, jacobi) -> (done, position, call, status)\n\n"
     "Steps n0 .. n0 + n_steps - 1; done is the number of whole steps made. position is -1 when all were "
     "made, else the index in the failing step's due list of the component whose call (0 fmi2SetReal, "
     "1 fmi2DoStep, 2 fmi2GetReal) returned status."},
    {"read_cold", read_cold, METH_VARARGS,
     "read_cold(plan, values, indices) -> (position, status)\n\n"
     "fmi2GetReal of the outputs no connection uses, of the listed components, into the value vector; "
     "position is -1 when all were read, else the position in indices of the component whose call "
     "returned status."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_stepper",
                                    "The master's fixed-step loop over FMI 2.0 Real connections, in C.", -1,
                                    methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__stepper(void) { return PyModule_Create(&module); }
