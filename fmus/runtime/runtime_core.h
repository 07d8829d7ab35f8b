/*
 * fuzzycosim FMU runtime, shared part: everything of the C layer over a Python slave
 * class that does not depend on the FMI version. fmi2_runtime.c (FMI 2.0) and
 * fmi3_runtime.c (FMI 3.0) include this file and add the entry points of their
 * standard; each is compiled on its own, as one translation unit.
 *
 * One binary per FMU (binaries/<platform>/<modelIdentifier>.so|.dll, SONAME = that
 * file name), compiled by `fuzzycosim build`. The slave is a Python object of the
 * FMU's class (pythonfmu's Fmi2Slave API, for both FMI versions); the layer marshals
 * the FMI calls to its methods and reports the outcome as an FMI status (FCS_OK ..
 * FCS_FATAL: fmi2Status and fmi3Status number them alike).
 *
 * Interpreter
 *   In a Python host (fmpy, the orchestrator, libcosimpy, Dask workers) the running
 *   interpreter is used: its C API is found in the process (dlsym RTLD_DEFAULT). In any
 *   other host the runtime loads libpython itself (RTLD_GLOBAL, so extension modules
 *   such as numpy resolve against it) and initializes it without signal handlers,
 *   with the home and module search path recorded at build time in
 *   resources/runtime.cfg; the environment variable FUZZYCOSIM_PYTHON, naming a Python
 *   executable, overrides them (the runtime asks that executable for its libpython,
 *   home and sys.path). The interpreter is never finalized: one the runtime did not
 *   start belongs to the host, and one it started lives until the process exits
 *   (extension modules such as numpy cannot be initialized twice in one process).
 *   libpython stays loaded; this library keeps no other state, so it can be unloaded
 *   and loaded again.
 *
 * Statuses
 *   A Python exception in any call gives an error, with the exception's type, message
 *   and innermost frame in the instance's log; a slave's do_step that returns False
 *   gives a discard. Fatal is returned only when the interpreter cannot be used.
 *   A KeyboardInterrupt raised while the FMU runs in a Python host is handed back to the
 *   host (PyErr_SetInterrupt) and the call returns an error.
 *
 * Threads
 *   Every call takes the GIL with PyGILState_Ensure, so instances may be driven from
 *   any host thread (one thread per instance at a time, as FMI requires).
 *
 * Logging
 *   Messages the slave queues (Fmi2Slave.log) are passed to the logger callback of the
 *   instance that produced them after each call; messages of status error and above
 *   always, others when logging is on and their category is enabled.
 */
#ifndef FUZZYCOSIM_RUNTIME_CORE_H
#define FUZZYCOSIM_RUNTIME_CORE_H

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <semaphore.h>
#include <unistd.h>
#endif

#include "pyapi.h"

#define FCS_MAGIC 0x46435331u       /* "FCS1": a live instance */
#define FCS_STATE_MAGIC 0x46435353u /* "FCSS": an FMU state */
#define FCS_MAX_PATH 8192

/* Statuses: the numbering of fcs_Status and fmi3Status (OK .. Fatal) */
typedef int fcs_Status;
#define FCS_OK 0
#define FCS_WARNING 1
#define FCS_DISCARD 2
#define FCS_ERROR 3
#define FCS_FATAL 4

typedef unsigned int fcs_vr; /* fcs_vr and fmi3ValueReference */

struct fcs_Instance;
/* Hand one message to the host's logger (set by the FMI layer; NULL: the host gave none). */
typedef void (*fcs_Deliver)(struct fcs_Instance *in, fcs_Status status, const char *category, const char *message);

/* ------------------------------------------------------------------ platform */
#ifdef _WIN32
/* Starting the interpreter must be serialized across every FMU library of the process
 * (each has its own statics): a mutex named after the process. */
static HANDLE g_mutex = NULL;
static void lock(void) {
    char name[64];
    snprintf(name, sizeof name, "Local\\fuzzycosim-runtime-%lu", (unsigned long)GetCurrentProcessId());
    g_mutex = CreateMutexA(NULL, FALSE, name);
    if (g_mutex) WaitForSingleObject(g_mutex, INFINITE);
}
static void unlock(void) {
    if (g_mutex) {
        ReleaseMutex(g_mutex);
        CloseHandle(g_mutex);
        g_mutex = NULL;
    }
}
static void *lib_open_global(const char *path) { return (void *)LoadLibraryA(path); }
static void *lib_sym(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static const char *lib_error(void) { return "LoadLibrary failed"; }
static void *find_loaded_python(void) {
    /* the python3X.dll of a Python host, if one is loaded */
    char name[32];
    for (int minor = 30; minor >= 6; --minor) {
        snprintf(name, sizeof name, "python3%d.dll", minor);
        HMODULE h = GetModuleHandleA(name);
        if (h && GetProcAddress(h, "Py_IsInitialized")) return (void *)h;
    }
    return NULL;
}
static int set_env(const char *k, const char *v) { return _putenv_s(k, v ? v : ""); }
static void lock_done(void) {}
#define popen _popen
#define pclose _pclose
#else
/* Starting the interpreter must be serialized across every FMU library of the process
 * (each has its own statics): a POSIX semaphore named after the process, removed
 * once the interpreter is up (a library that comes later and creates a new one finds
 * the interpreter running). The local mutex orders this library's own threads. */
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static sem_t *g_sem = SEM_FAILED;
static char g_sem_name[64];
static void lock(void) {
    pthread_mutex_lock(&g_lock);
    snprintf(g_sem_name, sizeof g_sem_name, "/fuzzycosim-runtime-%ld", (long)getpid());
    g_sem = sem_open(g_sem_name, O_CREAT, 0600, 1);
    if (g_sem != SEM_FAILED)
        while (sem_wait(g_sem) != 0 && errno == EINTR) {
        }
}
static void unlock(void) {
    if (g_sem != SEM_FAILED) {
        sem_post(g_sem);
        sem_close(g_sem);
        g_sem = SEM_FAILED;
    }
    pthread_mutex_unlock(&g_lock);
}
static void lock_done(void) { sem_unlink(g_sem_name); }
static void *lib_open_global(const char *path) { return dlopen(path, RTLD_NOW | RTLD_GLOBAL); }
static void *lib_sym(void *lib, const char *name) { return dlsym(lib, name); }
static const char *lib_error(void) {
    const char *e = dlerror();
    return e ? e : "unknown error";
}
static void *find_loaded_python(void) {
    return dlsym(RTLD_DEFAULT, "Py_IsInitialized") ? RTLD_DEFAULT : NULL;
}
static int set_env(const char *k, const char *v) { return v ? setenv(k, v, 1) : unsetenv(k); }
#endif

/* ------------------------------------------------------------------ Python API */
static fcs_PyApi py;
static int py_ready = 0;

static int resolve_api(void *lib, char *err, size_t errlen) {
    fcs_PyApi a;
    memset(&a, 0, sizeof a);
#define R(field, name)                                                        \
    do {                                                                      \
        *(void **)(&a.field) = lib_sym(lib, name);                            \
        if (!a.field) {                                                       \
            snprintf(err, errlen, "the Python library lacks %s", name);       \
            return 0;                                                         \
        }                                                                     \
    } while (0)
    R(IsInitialized, "Py_IsInitialized");
    R(InitializeEx, "Py_InitializeEx");
    R(EvalSaveThread, "PyEval_SaveThread");
    R(GILStateEnsure, "PyGILState_Ensure");
    R(GILStateRelease, "PyGILState_Release");
    R(IncRef, "Py_IncRef");
    R(DecRef, "Py_DecRef");
    R(ImportModule, "PyImport_ImportModule");
    R(CompileString, "Py_CompileString");
    R(ExecCodeModule, "PyImport_ExecCodeModule");
    R(GetAttrString, "PyObject_GetAttrString");
    R(Call, "PyObject_Call");
    R(CallFunctionObjArgs, "PyObject_CallFunctionObjArgs");
    R(TupleNew, "PyTuple_New");
    R(TupleSetItem, "PyTuple_SetItem");
    R(DictNew, "PyDict_New");
    R(DictSetItemString, "PyDict_SetItemString");
    R(UnicodeFromString, "PyUnicode_FromString");
    R(UnicodeAsUTF8AndSize, "PyUnicode_AsUTF8AndSize");
    R(FloatFromDouble, "PyFloat_FromDouble");
    R(FloatAsDouble, "PyFloat_AsDouble");
    R(LongFromLong, "PyLong_FromLong");
    R(LongFromUnsignedLong, "PyLong_FromUnsignedLong");
    R(LongAsLong, "PyLong_AsLong");
    R(BoolFromLong, "PyBool_FromLong");
    R(ObjectIsTrue, "PyObject_IsTrue");
    R(ListNew, "PyList_New");
    R(ListSetItem, "PyList_SetItem");
    R(SequenceSize, "PySequence_Size");
    R(SequenceGetItem, "PySequence_GetItem");
    R(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    R(BytesAsStringAndSize, "PyBytes_AsStringAndSize");
    R(ErrOccurred, "PyErr_Occurred");
    R(ErrFetch, "PyErr_Fetch");
    R(ErrNormalizeException, "PyErr_NormalizeException");
    R(ErrClear, "PyErr_Clear");
    R(ErrGivenExceptionMatches, "PyErr_GivenExceptionMatches");
    R(ErrSetInterrupt, "PyErr_SetInterrupt");
    R(GetAttr, "PyObject_GetAttr");
    R(SetAttr, "PyObject_SetAttr");
    *(void **)(&a.GetBuffer) = lib_sym(lib, "PyObject_GetBuffer");
    *(void **)(&a.BufferRelease) = lib_sym(lib, "PyBuffer_Release");
    if (!a.GetBuffer || !a.BufferRelease) a.GetBuffer = NULL, a.BufferRelease = NULL;
    R(ExcKeyboardInterrupt, "PyExc_KeyboardInterrupt");
    R(None, "_Py_NoneStruct");
#undef R
    py = a;
    return 1;
}

/* key=value lines of resources/runtime.cfg or of the FUZZYCOSIM_PYTHON query */
typedef struct {
    char guid[128];
    char entry[256];
    char library[FCS_MAX_PATH];
    char home[FCS_MAX_PATH];
    char path[4 * FCS_MAX_PATH];
} Config;

static void strip_eol(char *s) {
    size_t n = strlen(s);
    while (n && (s[n - 1] == '\n' || s[n - 1] == '\r')) s[--n] = '\0';
}

static void parse_line(Config *c, char *line) {
    strip_eol(line);
    char *eq = strchr(line, '=');
    if (!eq) return;
    *eq = '\0';
    const char *k = line, *v = eq + 1;
#define SETF(field) snprintf(c->field, sizeof c->field, "%s", v)
    if (!strcmp(k, "guid")) SETF(guid);
    else if (!strcmp(k, "entry")) SETF(entry);
    else if (!strcmp(k, "python_library")) SETF(library);
    else if (!strcmp(k, "python_home")) SETF(home);
    else if (!strcmp(k, "python_path")) SETF(path);
#undef SETF
}

static int read_config(const char *resources, Config *c, char *err, size_t errlen) {
    char file[FCS_MAX_PATH + 32];
    snprintf(file, sizeof file, "%s/runtime.cfg", resources);
    FILE *f = fopen(file, "r");
    if (!f) {
        snprintf(err, errlen, "cannot read %s: %s", file, strerror(errno));
        return 0;
    }
    char *line = (char *)malloc(sizeof c->path + 64);
    if (!line) {
        fclose(f);
        snprintf(err, errlen, "out of memory");
        return 0;
    }
    while (fgets(line, (int)(sizeof c->path + 64), f)) parse_line(c, line);
    free(line);
    fclose(f);
    if (!c->entry[0]) {
        snprintf(err, errlen, "%s names no entry module", file);
        return 0;
    }
    return 1;
}

/* Ask the Python executable named by FUZZYCOSIM_PYTHON for its library, home and path. */
static int query_python(const char *exe, Config *c, char *err, size_t errlen) {
    static const char script[] =
        "import os,sys,sysconfig as s;"
        "d=s.get_config_var('LIBDIR') or '';"
        "n=[s.get_config_var(k) for k in ('INSTSONAME','LDLIBRARY')];"
        "c=[os.path.join(p,x) for x in n if x for p in (d,os.path.join(sys.base_prefix,'lib'),sys.base_prefix)];"
        "c=[x for x in c if os.path.isfile(x)];"
        "print('python_library='+(c[0] if c else ''));"
        "print('python_home='+sys.base_prefix);"
        "print('python_path='+os.pathsep.join(p for p in sys.path if p))";
    char cmd[FCS_MAX_PATH + sizeof script + 64];
#ifdef _WIN32
    snprintf(cmd, sizeof cmd, "\"\"%s\" -c \"%s\"\"", exe, script);
#else
    snprintf(cmd, sizeof cmd, "'%s' -c \"%s\"", exe, script);
#endif
    FILE *p = popen(cmd, "r");
    if (!p) {
        snprintf(err, errlen, "FUZZYCOSIM_PYTHON=%s cannot be run", exe);
        return 0;
    }
    char *line = (char *)malloc(sizeof c->path + 64);
    c->library[0] = c->home[0] = c->path[0] = '\0';
    while (line && fgets(line, (int)(sizeof c->path + 64), p)) parse_line(c, line);
    free(line);
    int rc = pclose(p);
    if (rc != 0 || !c->library[0]) {
        snprintf(err, errlen, "FUZZYCOSIM_PYTHON=%s: %s", exe,
                 rc != 0 ? "not a working Python executable" : "that Python has no shared libpython");
        return 0;
    }
    return 1;
}

/* Make the Python C API usable: the host's interpreter, or one started here. */
static int ensure_python(const Config *cfg, char *err, size_t errlen) {
    int ok = 0;
    lock();
    if (py_ready) {
        unlock();
        return 1;
    }
    void *host = find_loaded_python();
    if (host) {
        ok = resolve_api(host, err, errlen);
        if (ok && !py.IsInitialized()) {
            /* libpython is in the process but nobody started it: do it here */
            host = NULL;
        }
    }
    if (!host) {
        Config c = *cfg;
        const char *override = getenv("FUZZYCOSIM_PYTHON");
        if (override && *override && !query_python(override, &c, err, errlen)) goto done;
        if (!c.library[0]) {
            snprintf(err, errlen, "no Python library recorded in resources/runtime.cfg; "
                     "set FUZZYCOSIM_PYTHON to a Python 3 executable");
            goto done;
        }
        void *lib = lib_open_global(c.library);
        if (!lib) {
            snprintf(err, errlen, "cannot load %s (%s); set FUZZYCOSIM_PYTHON to a Python 3 "
                     "executable that has the packages of resources/requirements.txt",
                     c.library, lib_error());
            goto done;
        }
        if (!resolve_api(lib, err, errlen)) goto done;
        if (!py.IsInitialized()) {
            /* the interpreter reads these at initialization only; restore the host's after */
            const char *names[] = {"PYTHONHOME", "PYTHONPATH", "PYTHONNOUSERSITE", "PYTHONSTARTUP"};
            char *saved[4];
            for (int i = 0; i < 4; ++i) {
                const char *v = getenv(names[i]);
                saved[i] = v ? strdup(v) : NULL;
            }
            set_env("PYTHONHOME", c.home[0] ? c.home : NULL);
            set_env("PYTHONPATH", c.path[0] ? c.path : NULL);
            set_env("PYTHONNOUSERSITE", "1");
            set_env("PYTHONSTARTUP", NULL);
            py.InitializeEx(0); /* no signal handlers: the host keeps its own */
            for (int i = 0; i < 4; ++i) {
                set_env(names[i], saved[i]);
                free(saved[i]);
            }
            if (!py.IsInitialized()) {
                snprintf(err, errlen, "the Python interpreter of %s did not start", c.library);
                goto done;
            }
            py.EvalSaveThread(); /* release the GIL: every call takes it with PyGILState_Ensure */
        }
    }
    py_ready = 1;
    ok = 1;
    lock_done(); /* the interpreter runs: later libraries need no lock to find it */
done:
    unlock();
    return ok;
}

/* ------------------------------------------------------------------ instance */
typedef struct {
    fcs_vr *vr;
    size_t n, cap;
    PyObject *list;
} VrCache;

typedef struct fcs_Instance {
    unsigned magic;
    char *name;
    char resources[FCS_MAX_PATH];
    Config cfg;
    fcs_Deliver deliver;
    void (*logger)(void); /* the host's logger callback, called by `deliver` */
    void *env;            /* the host's environment pointer for it */
    int logging_on;
    char **categories; /* enabled categories; NULL: all */
    size_t n_categories;
    int visible;
    char api[8]; /* "fmi2" or "fmi3": the slave's fmi_api (its messages name the functions so) */
    PyObject *runtime; /* the bootstrap module */
    PyObject *cls;
    PyObject *slave;
    PyObject *m_do_step, *m_get_real, *m_set_real, *m_get_integer, *m_set_integer;
    PyObject *log_queue;
    VrCache get_cache, set_cache;
    PyObject *strings; /* keeps the strings of the last string get alive */
    double last_time;
    /* fast path (slave.fmi_fast_access): Real variables read and written directly while stepping */
    size_t n_fast;
    PyObject **fast_attr; /* attribute name per value reference (NULL: not direct) */
    long *fast_flat;      /* -1 float attribute, >= 0 index into a float64 array */
    char *fast_settable;
    double *fast_bound; /* largest magnitude a directly written input accepts */
    int stepping; /* slave.fmi_fast_ready() after the last lifecycle call */
    /* FMI 3.0 layer (slave.fmi3_layout()): per scalar value reference, the size of the
     * variable starting there (0 inside an array) and its type character */
    size_t n_layout;
    int *layout_size;
    char *layout_type;
    fcs_vr *expanded; /* scratch list of scalar value references */
    size_t expanded_cap;
    int stop_reported; /* terminateSimulation was returned (a slave's stop request is reported once) */
    /* A refused step that the host tries again unchanged (same t and h, same state, the same
     * values set before it) can only be refused again: the FMU then ends the simulation
     * (fmi2Terminated, terminateSimulation). set_digest hashes every value set since the
     * last step; a state change (set state, reset) forgets the refusal. */
    uint64_t set_digest;
    uint64_t refused_digest;
    double refused_t, refused_h;
    int refused;      /* the last step was refused (refused_*: which one) */
    int cannot_go_on; /* a step was refused again unchanged: the simulation must end */
} Instance;

#define FCS_FNV_OFFSET 1469598103934665603ull
static uint64_t fnv(uint64_t h, const void *data, size_t n) {
    const unsigned char *p = (const unsigned char *)data;
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

/* The state changed other than by a step (set state, reset): no refusal is a repetition. */
static void forget_refusal(Instance *in) {
    in->refused = 0;
    in->cannot_go_on = 0;
}

typedef struct {
    unsigned magic;
    PyObject *state;
    PyObject *bytes; /* serialized form, made when its size is asked */
} State;

static void emit(Instance *in, fcs_Status status, const char *category, const char *msg) {
    if (!in->deliver) return;
    if (status < FCS_ERROR) {
        if (!in->logging_on) return;
        if (in->categories) {
            int on = 0;
            for (size_t i = 0; i < in->n_categories; ++i)
                if (!strcmp(in->categories[i], category) || !strcmp(in->categories[i], "logAll")) on = 1;
            if (!on) return;
        }
    }
    in->deliver(in, status, category, msg);
}

static void emitf(Instance *in, fcs_Status status, const char *category, const char *fmt, ...) {
    char msg[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(in, status, category, msg);
}

/* Pass the slave's queued messages to the host's logger (GIL held). */
static void flush_log(Instance *in) {
    if (!in->log_queue) return;
    fcs_ssize_t n = py.SequenceSize(in->log_queue);
    if (n <= 0) {
        if (n < 0) py.ErrClear();
        return;
    }
    PyObject *drain = py.GetAttrString(in->runtime, "drain");
    PyObject *items = drain ? py.CallFunctionObjArgs(drain, in->log_queue, NULL) : NULL;
    if (drain) py.DecRef(drain);
    if (!items) {
        py.ErrClear();
        return;
    }
    fcs_ssize_t m = py.SequenceSize(items);
    for (fcs_ssize_t i = 0; i < m; ++i) {
        PyObject *t = py.SequenceGetItem(items, i);
        PyObject *s = t ? py.SequenceGetItem(t, 0) : NULL;
        PyObject *c = t ? py.SequenceGetItem(t, 1) : NULL;
        PyObject *g = t ? py.SequenceGetItem(t, 2) : NULL;
        if (s && c && g) {
            long status = py.LongAsLong(s);
            const char *cat = py.UnicodeAsUTF8AndSize(c, NULL);
            const char *msg = py.UnicodeAsUTF8AndSize(g, NULL);
            if (cat && msg) emit(in, (fcs_Status)status, cat, msg);
        }
        if (s) py.DecRef(s);
        if (c) py.DecRef(c);
        if (g) py.DecRef(g);
        if (t) py.DecRef(t);
        if (py.ErrOccurred()) py.ErrClear();
    }
    py.DecRef(items);
}

/* Report the pending Python exception of `function` (GIL held); the status to return. */
static fcs_Status report_exception(Instance *in, const char *function) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.ErrFetch(&type, &value, &tb);
    if (!type) return FCS_ERROR;
    py.ErrNormalizeException(&type, &value, &tb);
    if (tb && value) {
        /* attach the traceback so that describe() finds the innermost frame */
        PyObject *with = py.GetAttrString(value, "with_traceback");
        if (with) {
            PyObject *r = py.CallFunctionObjArgs(with, tb, NULL);
            if (r) py.DecRef(r);
            py.DecRef(with);
        }
        py.ErrClear();
    }
    int interrupted = py.ErrGivenExceptionMatches(type, *py.ExcKeyboardInterrupt);
    char text[2048] = "unknown Python error";
    PyObject *describe = in->runtime ? py.GetAttrString(in->runtime, "describe") : NULL;
    PyObject *line = (describe && value) ? py.CallFunctionObjArgs(describe, value, NULL) : NULL;
    if (line) {
        const char *s = py.UnicodeAsUTF8AndSize(line, NULL);
        if (s) snprintf(text, sizeof text, "%s", s);
        py.DecRef(line);
    }
    if (describe) py.DecRef(describe);
    py.ErrClear();
    py.DecRef(type);
    if (value) py.DecRef(value);
    if (tb) py.DecRef(tb);
    flush_log(in);
    if (interrupted) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: interrupted; the interrupt is handed back to the host", function);
        py.ErrSetInterrupt();
        return FCS_ERROR;
    }
    emitf(in, FCS_ERROR, "logStatusError", "%s: %s", function, text);
    return FCS_ERROR;
}

static Instance *checked(void *c) {
    Instance *in = (Instance *)c;
    return (in && in->magic == FCS_MAGIC) ? in : NULL;
}

#define ENTER(fn)                   \
    Instance *in = checked(c);      \
    if (!in) return FCS_ERROR;      \
    int gil_ = py.GILStateEnsure(); \
    const char *fn_ = fn;           \
    (void)fn_
#define LEAVE(st)                  \
    do {                           \
        fcs_Status s_ = (st);      \
        py.GILStateRelease(gil_);  \
        return s_;                 \
    } while (0)

static PyObject *attr(PyObject *o, const char *name) { return py.GetAttrString(o, name); }

static void clear_ref(PyObject **p) {
    if (*p) {
        py.DecRef(*p);
        *p = NULL;
    }
}

static void drop_fast(Instance *in) {
    for (size_t i = 0; i < in->n_fast; ++i)
        if (in->fast_attr[i]) py.DecRef(in->fast_attr[i]);
    free(in->fast_attr);
    free(in->fast_flat);
    free(in->fast_settable);
    free(in->fast_bound);
    in->fast_bound = NULL;
    in->fast_attr = NULL;
    in->fast_flat = NULL;
    in->fast_settable = NULL;
    in->n_fast = 0;
    in->stepping = 0;
}

/* Read the slave's fast-access table (GIL held); without one every call goes to Python. */
static void load_fast(Instance *in) {
    PyObject *m = attr(in->slave, "fmi_fast_access");
    PyObject *table = m ? py.CallFunctionObjArgs(m, NULL) : NULL;
    if (m) py.DecRef(m);
    if (!table || table == py.None) {
        if (table) py.DecRef(table);
        py.ErrClear();
        return;
    }
    fcs_ssize_t n = py.SequenceSize(table);
    if (n > 0) {
        in->fast_attr = (PyObject **)calloc((size_t)n, sizeof(PyObject *));
        in->fast_flat = (long *)calloc((size_t)n, sizeof(long));
        in->fast_settable = (char *)calloc((size_t)n, 1);
        in->fast_bound = (double *)calloc((size_t)n, sizeof(double));
    }
    if (n <= 0 || !in->fast_attr || !in->fast_flat || !in->fast_settable || !in->fast_bound) {
        py.DecRef(table);
        py.ErrClear();
        drop_fast(in);
        return;
    }
    in->n_fast = (size_t)n;
    for (fcs_ssize_t i = 0; i < n; ++i) {
        PyObject *e = py.SequenceGetItem(table, i);
        PyObject *name = e ? py.SequenceGetItem(e, 0) : NULL;
        PyObject *flat = e ? py.SequenceGetItem(e, 1) : NULL;
        PyObject *set = e ? py.SequenceGetItem(e, 2) : NULL;
        /* the bound (4th item): without one, a directly written input is never writable */
        PyObject *bound = e && py.SequenceSize(e) > 3 ? py.SequenceGetItem(e, 3) : NULL;
        py.ErrClear();
        double b = bound ? py.FloatAsDouble(bound) : -1.0;
        long f = flat ? py.LongAsLong(flat) : -2;
        if (name && f >= -1) {
            in->fast_attr[i] = name;
            name = NULL;
            in->fast_flat[i] = f;
            in->fast_settable[i] = set && py.ObjectIsTrue(set) > 0 && b >= 0.0;
            in->fast_bound[i] = b;
        }
        if (bound) py.DecRef(bound);
        if (name) py.DecRef(name);
        if (flat) py.DecRef(flat);
        if (set) py.DecRef(set);
        if (e) py.DecRef(e);
        py.ErrClear();
    }
    py.DecRef(table);
}

/* After a lifecycle call: may the fast path be used now? (GIL held) */
static void update_stepping(Instance *in) {
    in->stepping = 0;
    if (!in->n_fast || !in->slave) return;
    PyObject *m = attr(in->slave, "fmi_fast_ready");
    PyObject *r = m ? py.CallFunctionObjArgs(m, NULL) : NULL;
    if (m) py.DecRef(m);
    in->stepping = r && py.ObjectIsTrue(r) > 0;
    if (r) py.DecRef(r);
    py.ErrClear();
}

/* One direct read (write when `value_in`): 1 done, 0 leave it to Python (GIL held, no error pending). */
/* The float64 array behind the last attribute a run of fast accesses touched: the values
 * of one get or set call that lie in one array export its buffer once (no Python code runs
 * between them, so the attribute cannot change). fast_done releases it. */
typedef struct {
    PyObject *name; /* the attribute name the view is of (NULL: none) */
    PyObject *arr;
    fcs_Py_buffer view;
    int ok; /* the view is a float64 buffer */
} FastCursor;

static void fast_done(FastCursor *cur) {
    if (cur->name) {
        if (cur->ok) py.BufferRelease(&cur->view);
        py.DecRef(cur->arr);
        cur->name = NULL;
        cur->arr = NULL;
        cur->ok = 0;
    }
}

/* Read (value_out) or write (value_in) one Real directly; 0 when the runtime must leave it
 * to the slave's get_real/set_real. */
static int fast_value(Instance *in, FastCursor *cur, fcs_vr vr, double *value_out, const double *value_in) {
    if (vr >= in->n_fast || !in->fast_attr[vr] || (value_in && !in->fast_settable[vr])) return 0;
    long flat = in->fast_flat[vr];
    if (flat < 0) {
        if (value_in) {
            PyObject *v = py.FloatFromDouble(*value_in);
            int ok = v && py.SetAttr(in->slave, in->fast_attr[vr], v) == 0;
            if (v) py.DecRef(v);
            if (!ok) py.ErrClear();
            return ok;
        }
        PyObject *v = py.GetAttr(in->slave, in->fast_attr[vr]);
        if (!v) {
            py.ErrClear();
            return 0;
        }
        double d = py.FloatAsDouble(v);
        py.DecRef(v);
        if (d == -1.0 && py.ErrOccurred()) {
            py.ErrClear();
            return 0;
        }
        *value_out = d;
        return 1;
    }
    if (!py.GetBuffer) return 0;
    if (cur->name != in->fast_attr[vr]) {
        fast_done(cur);
        PyObject *arr = py.GetAttr(in->slave, in->fast_attr[vr]);
        if (!arr) {
            py.ErrClear();
            return 0;
        }
        cur->name = in->fast_attr[vr];
        cur->arr = arr;
        if (py.GetBuffer(arr, &cur->view, FCS_PyBUF_FORMAT | (value_in ? FCS_PyBUF_WRITABLE : 0)) == 0) {
            const char *fmt = cur->view.format ? cur->view.format : "B";
            if (fmt[0] == '<' || fmt[0] == '=' || fmt[0] == '@') fmt++;
            cur->ok = 1;
            if (!(cur->view.itemsize == (fcs_ssize_t)sizeof(double) && fmt[0] == 'd' && fmt[1] == '\0')) {
                fast_done(cur);
                py.ErrClear();
                return 0;
            }
        } else {
            fast_done(cur);
            py.ErrClear();
            return 0;
        }
    }
    if ((flat + 1) * (fcs_ssize_t)sizeof(double) > cur->view.len) return 0;
    if (value_in) ((double *)cur->view.buf)[flat] = *value_in;
    else *value_out = ((double *)cur->view.buf)[flat];
    return 1;
}

static void drop_slave(Instance *in) {
    drop_fast(in);
    clear_ref(&in->m_do_step);
    clear_ref(&in->m_get_real);
    clear_ref(&in->m_set_real);
    clear_ref(&in->m_get_integer);
    clear_ref(&in->m_set_integer);
    clear_ref(&in->log_queue);
    clear_ref(&in->get_cache.list);
    clear_ref(&in->set_cache.list);
    in->get_cache.n = in->set_cache.n = 0;
    clear_ref(&in->strings);
    clear_ref(&in->slave);
}

/* Create the slave object (GIL held); 0 with the exception pending on failure. */
static int make_slave(Instance *in) {
    PyObject *kwargs = py.DictNew(), *args = py.TupleNew(0);
    PyObject *name = py.UnicodeFromString(in->name), *res = py.UnicodeFromString(in->resources);
    PyObject *vis = py.BoolFromLong(in->visible);
    PyObject *api = py.UnicodeFromString(in->api);
    int ok = kwargs && args && name && res && vis && api && py.DictSetItemString(kwargs, "instance_name", name) == 0 &&
             py.DictSetItemString(kwargs, "resources", res) == 0 &&
             py.DictSetItemString(kwargs, "visible", vis) == 0 && py.DictSetItemString(kwargs, "fmi_api", api) == 0;
    if (ok) {
        in->slave = py.Call(in->cls, args, kwargs);
        ok = in->slave != NULL;
    }
    if (kwargs) py.DecRef(kwargs);
    if (args) py.DecRef(args);
    if (name) py.DecRef(name);
    if (res) py.DecRef(res);
    if (vis) py.DecRef(vis);
    if (api) py.DecRef(api);
    if (!ok) return 0;
    in->m_do_step = attr(in->slave, "do_step");
    in->m_get_real = attr(in->slave, "get_real");
    in->m_set_real = attr(in->slave, "set_real");
    in->m_get_integer = attr(in->slave, "get_integer");
    in->m_set_integer = attr(in->slave, "set_integer");
    in->log_queue = attr(in->slave, "log_queue");
    load_fast(in);
    return in->m_do_step && in->m_get_real && in->m_set_real && in->m_get_integer && in->m_set_integer &&
           in->log_queue;
}

/* file:///a/b%20c/ -> /a/b c (and file:/C:/x -> C:/x on Windows) */
static int uri_to_path(const char *uri, char *out, size_t outlen) {
    const char *p = uri;
    if (!strncmp(p, "file://", 7)) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
    } else if (!strncmp(p, "file:", 5)) {
        p += 5;
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] && p[2] == ':') p++;
#endif
    size_t o = 0;
    for (; *p && o + 1 < outlen; ++p) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end == '\0') {
                out[o++] = (char)v;
                p += 2;
                continue;
            }
        }
        out[o++] = *p;
    }
    out[o] = '\0';
    while (o > 1 && (out[o - 1] == '/' || out[o - 1] == '\\')) out[--o] = '\0';
    return o > 0;
}

/* resources/ beside this library when the host gives no location */
static int own_resources(char *out, size_t outlen) {
#ifdef _WIN32
    HMODULE h = NULL;
    char path[MAX_PATH];
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)&own_resources, &h) ||
        !GetModuleFileNameA(h, path, MAX_PATH))
        return 0;
#else
    Dl_info info;
    if (!dladdr((void *)&own_resources, &info) || !info.dli_fname) return 0;
    char path[FCS_MAX_PATH];
    snprintf(path, sizeof path, "%s", info.dli_fname);
#endif
    /* <unzip>/binaries/<platform>/<name>.so -> <unzip>/resources */
    for (int up = 0; up < 3; ++up) {
        char *s = strrchr(path, '/');
        char *b = strrchr(path, '\\');
        if (b > s) s = b;
        if (!s) return 0;
        *s = '\0';
    }
    snprintf(out, outlen, "%s/resources", path);
    return 1;
}

/* ------------------------------------------------------------------ lifecycle */
/* Create an instance: read resources/runtime.cfg, check the GUID (instantiation token),
 * start or find the interpreter, load the bootstrap module and the slave class and
 * construct the slave (with fmi_api=`api`, "fmi2" or "fmi3"). `fn` names the FMI function
 * for the log; NULL on failure (logged). */
static Instance *core_instantiate(const char *api, const char *fn, const char *instanceName, const char *token,
                                  const char *resourceLocation, int visible, int loggingOn, fcs_Deliver deliver,
                                  void (*logger)(void), void *env) {
    const char *name = instanceName ? instanceName : "";
    char err[6000] = "";
    Instance *in = (Instance *)calloc(1, sizeof(Instance));
    if (!in) return NULL;
    in->name = (char *)malloc(strlen(name) + 1);
    if (!in->name) {
        free(in);
        return NULL;
    }
    strcpy(in->name, name);
    in->deliver = logger ? deliver : NULL;
    in->logger = logger;
    in->env = env;
    in->logging_on = loggingOn ? 1 : 0;
    in->visible = visible ? 1 : 0;
    snprintf(in->api, sizeof in->api, "%s", api);
#define FAIL(...)                                                                  \
    do {                                                                           \
        char m_[6000];                                                             \
        snprintf(m_, sizeof m_, __VA_ARGS__);                                      \
        if (in->deliver) in->deliver(in, FCS_ERROR, "logStatusError", m_);         \
        else fprintf(stderr, "%s %s: %s\n", fn, name, m_);                         \
        goto fail;                                                                 \
    } while (0)
    if (resourceLocation && *resourceLocation) {
        if (!uri_to_path(resourceLocation, in->resources, sizeof in->resources))
            FAIL("invalid resource location %s", resourceLocation);
    } else if (!own_resources(in->resources, sizeof in->resources)) {
        FAIL("no resource location given and the FMU's own folder cannot be found");
    }
    if (!read_config(in->resources, &in->cfg, err, sizeof err)) FAIL("%s", err);
    if (token && in->cfg.guid[0] && strcmp(token, in->cfg.guid) != 0)
        FAIL("%s %s does not match this FMU's %s", strcmp(api, "fmi3") ? "GUID" : "instantiation token", token,
             in->cfg.guid);
    if (!ensure_python(&in->cfg, err, sizeof err)) FAIL("%s", err);
    {
        int gil = py.GILStateEnsure();
        int ok = 0;
        char modname[300], file[FCS_MAX_PATH + 300];
        snprintf(modname, sizeof modname, "%s__runtime", in->cfg.entry);
        PyObject *mod = py.ImportModule("sys"), *mods = mod ? attr(mod, "modules") : NULL;
        if (mod) py.DecRef(mod);
        /* the bootstrap module: once per FMU and process */
        if (mods) {
            PyObject *get = attr(mods, "get");
            PyObject *key = py.UnicodeFromString(modname);
            PyObject *found = (get && key) ? py.CallFunctionObjArgs(get, key, NULL) : NULL;
            if (found && found != py.None) in->runtime = found;
            else if (found) py.DecRef(found);
            if (get) py.DecRef(get);
            if (key) py.DecRef(key);
            py.DecRef(mods);
        }
        py.ErrClear();
        if (!in->runtime) {
            snprintf(file, sizeof file, "%s/fuzzycosim_runtime.py", in->resources);
            FILE *f = fopen(file, "rb");
            if (f) {
                fseek(f, 0, SEEK_END);
                long size = ftell(f);
                fseek(f, 0, SEEK_SET);
                char *src = size >= 0 ? (char *)malloc((size_t)size + 1) : NULL;
                if (src && fread(src, 1, (size_t)size, f) == (size_t)size) {
                    src[size] = '\0';
                    PyObject *code = py.CompileString(src, file, FCS_PY_FILE_INPUT);
                    if (code) {
                        in->runtime = py.ExecCodeModule(modname, code);
                        py.DecRef(code);
                    }
                }
                free(src);
                fclose(f);
            } else {
                snprintf(err, sizeof err, "cannot read %s: %s", file, strerror(errno));
            }
        }
        if (in->runtime) {
            PyObject *load = attr(in->runtime, "load_class");
            snprintf(file, sizeof file, "%s/%s.py", in->resources, in->cfg.entry);
            PyObject *a = py.UnicodeFromString(in->cfg.entry), *b = py.UnicodeFromString(file);
            in->cls = (load && a && b) ? py.CallFunctionObjArgs(load, a, b, NULL) : NULL;
            if (load) py.DecRef(load);
            if (a) py.DecRef(a);
            if (b) py.DecRef(b);
            ok = in->cls && make_slave(in);
        }
        if (!ok) {
            if (py.ErrOccurred()) {
                in->magic = FCS_MAGIC; /* for report_exception's logging */
                report_exception(in, fn);
                in->magic = 0;
            } else if (err[0]) {
                emitf(in, FCS_ERROR, "logStatusError", "%s: %s", fn, err);
            }
            drop_slave(in);
            clear_ref(&in->cls);
            clear_ref(&in->runtime);
            py.GILStateRelease(gil);
            free(in->name);
            free(in);
            return NULL;
        }
        flush_log(in);
        py.GILStateRelease(gil);
    }
    in->set_digest = FCS_FNV_OFFSET;
    in->magic = FCS_MAGIC;
    return in;
fail:
    free(in->name);
    free(in);
    return NULL;
#undef FAIL
}

static void free_categories(Instance *in) {
    for (size_t i = 0; i < in->n_categories; ++i) free(in->categories[i]);
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
}

static void core_free(void *c) {
    Instance *in = checked(c);
    if (!in) return;
    int gil = py.GILStateEnsure();
    flush_log(in);
    drop_slave(in);
    clear_ref(&in->cls);
    clear_ref(&in->runtime);
    py.GILStateRelease(gil);
    free(in->get_cache.vr);
    free(in->set_cache.vr);
    free(in->layout_size);
    free(in->layout_type);
    free(in->expanded);
    free_categories(in);
    in->magic = 0;
    free(in->name);
    free(in);
}

static fcs_Status core_set_debug_logging(void *c, int loggingOn, size_t nCategories, const char *const categories[]) {
    Instance *in = checked(c);
    if (!in) return FCS_ERROR;
    in->logging_on = loggingOn ? 1 : 0;
    free_categories(in);
    if (nCategories > 0 && categories) {
        in->categories = (char **)calloc(nCategories, sizeof(char *));
        if (!in->categories) return FCS_ERROR;
        for (size_t i = 0; i < nCategories; ++i) {
            const char *s = categories[i] ? categories[i] : "";
            in->categories[i] = (char *)malloc(strlen(s) + 1);
            if (in->categories[i]) strcpy(in->categories[i], s);
            else in->categories[i] = NULL;
            in->n_categories = i + 1;
            if (!in->categories[i]) return FCS_ERROR;
        }
    }
    return FCS_OK;
}

/* Call slave.<method>(*args) and map the outcome (GIL held). */
static fcs_Status call_method(Instance *in, const char *function, const char *method, PyObject *a, PyObject *b,
                              PyObject *d) {
    PyObject *m = attr(in->slave, method);
    PyObject *r = m ? py.CallFunctionObjArgs(m, a, b, d, NULL) : NULL;
    if (m) py.DecRef(m);
    if (!r) {
        fcs_Status st = report_exception(in, function);
        update_stepping(in);
        return st;
    }
    py.DecRef(r);
    flush_log(in);
    update_stepping(in);
    return FCS_OK;
}

static fcs_Status core_setup_experiment(void *c, const char *fn, int toleranceDefined, double tolerance,
                                        double startTime, int stopTimeDefined, double stopTime) {
    ENTER(fn);
    PyObject *t0 = py.FloatFromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? py.FloatFromDouble(stopTime) : (py.IncRef(py.None), py.None);
    PyObject *tol = toleranceDefined ? py.FloatFromDouble(tolerance) : (py.IncRef(py.None), py.None);
    in->last_time = startTime;
    fcs_Status s = call_method(in, fn_, "setup_experiment", t0, t1, tol);
    py.DecRef(t0);
    py.DecRef(t1);
    py.DecRef(tol);
    LEAVE(s);
}

/* A lifecycle call without arguments: enter/exit initialization, terminate. */
static fcs_Status core_call(void *c, const char *fn, const char *method) {
    ENTER(fn);
    LEAVE(call_method(in, fn_, method, NULL, NULL, NULL));
}

static fcs_Status core_reset(void *c, const char *fn) {
    ENTER(fn);
    forget_refusal(in);
    drop_slave(in);
    if (!make_slave(in)) {
        fcs_Status s = report_exception(in, fn_);
        drop_slave(in);
        LEAVE(s == FCS_OK ? FCS_ERROR : s);
    }
    flush_log(in);
    update_stepping(in);
    LEAVE(FCS_OK);
}

/* ------------------------------------------------------------------ values */
/* The Python list of value references, reused while the host asks for the same ones. */
static PyObject *vr_list(VrCache *vc, const fcs_vr vr[], size_t n) {
    if (vc->list && vc->n == n && (n == 0 || memcmp(vc->vr, vr, n * sizeof *vr) == 0)) return vc->list;
    clear_ref(&vc->list);
    if (n > vc->cap) {
        fcs_vr *p = (fcs_vr *)realloc(vc->vr, n * sizeof *vr);
        if (!p) return NULL;
        vc->vr = p;
        vc->cap = n;
    }
    PyObject *list = py.ListNew((fcs_ssize_t)n);
    if (!list) return NULL;
    for (size_t i = 0; i < n; ++i) {
        PyObject *v = py.LongFromUnsignedLong(vr[i]);
        if (!v) {
            py.DecRef(list);
            return NULL;
        }
        py.ListSetItem(list, (fcs_ssize_t)i, v);
    }
    if (n) memcpy(vc->vr, vr, n * sizeof *vr);
    vc->n = n;
    vc->list = list;
    return list;
}

static int nvr_ok(Instance *in, const char *fn, const fcs_vr vr[], size_t nvr, const void *value) {
    if (nvr > 0 && (!vr || !value)) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: null array for %zu values", fn, nvr);
        return 0;
    }
    return 1;
}

/* value types: double, int, int (FMI 2.0 Boolean), C99 bool (FMI 3.0 Boolean), const char * */
typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_BOOL8, T_STRING } VType;

static fcs_Status get_values(void *c, const char *fn, const char *method, VType type, const fcs_vr vr[], size_t nvr,
                             void *value) {
    ENTER(fn);
    if (!nvr_ok(in, fn_, vr, nvr, value)) LEAVE(FCS_ERROR);
    if (nvr == 0) LEAVE(FCS_OK);
    if (type == T_REAL && in->stepping) {
        size_t i = 0;
        FastCursor cur = {0};
        while (i < nvr && fast_value(in, &cur, vr[i], &((double *)value)[i], NULL)) ++i;
        fast_done(&cur);
        if (i == nvr) LEAVE(FCS_OK);
    }
    PyObject *m = type == T_REAL ? in->m_get_real : type == T_INTEGER ? in->m_get_integer : NULL;
    PyObject *owned = NULL;
    if (!m) m = owned = attr(in->slave, method);
    PyObject *vrs = m ? vr_list(&in->get_cache, vr, nvr) : NULL;
    PyObject *r = vrs ? py.CallFunctionObjArgs(m, vrs, NULL) : NULL;
    if (owned) py.DecRef(owned);
    if (!r) LEAVE(report_exception(in, fn_));
    fcs_ssize_t n = py.SequenceSize(r);
    fcs_Status st = FCS_OK;
    if (n != (fcs_ssize_t)nvr) {
        py.ErrClear();
        emitf(in, FCS_ERROR, "logStatusError", "%s: the slave returned %ld values for %zu references", fn_, (long)n,
              nvr);
        st = FCS_ERROR;
    }
    PyObject *keep = NULL;
    if (st == FCS_OK && type == T_STRING) {
        keep = py.ListNew((fcs_ssize_t)nvr);
        if (!keep) st = FCS_ERROR;
    }
    for (size_t i = 0; st == FCS_OK && i < nvr; ++i) {
        PyObject *item = py.SequenceGetItem(r, (fcs_ssize_t)i);
        if (!item) {
            st = report_exception(in, fn_);
            break;
        }
        switch (type) {
        case T_REAL: ((double *)value)[i] = py.FloatAsDouble(item); break;
        case T_INTEGER: ((int *)value)[i] = (int)py.LongAsLong(item); break;
        case T_BOOLEAN: ((int *)value)[i] = py.ObjectIsTrue(item) > 0 ? 1 : 0; break;
        case T_BOOL8: ((bool *)value)[i] = py.ObjectIsTrue(item) > 0; break;
        case T_STRING: {
            const char *s = py.UnicodeAsUTF8AndSize(item, NULL);
            ((const char **)value)[i] = s;
            if (s) {
                py.IncRef(item);
                py.ListSetItem(keep, (fcs_ssize_t)i, item);
            }
            break;
        }
        }
        py.DecRef(item);
        if (py.ErrOccurred()) st = report_exception(in, fn_);
    }
    py.DecRef(r);
    if (keep) {
        if (st == FCS_OK) {
            clear_ref(&in->strings);
            in->strings = keep;
        } else {
            py.DecRef(keep);
        }
    }
    if (st == FCS_OK) flush_log(in);
    LEAVE(st);
}

static fcs_Status set_values(void *c, const char *fn, const char *method, VType type, const fcs_vr vr[], size_t nvr,
                             const void *value) {
    ENTER(fn);
    if (!nvr_ok(in, fn_, vr, nvr, value)) LEAVE(FCS_ERROR);
    if (nvr == 0) LEAVE(FCS_OK);
    {
        uint64_t d = fnv(in->set_digest, &type, sizeof type);
        d = fnv(d, vr, nvr * sizeof *vr);
        if (type == T_STRING) {
            for (size_t i = 0; i < nvr; ++i) {
                const char *s = ((const char *const *)value)[i];
                d = s ? fnv(d, s, strlen(s) + 1) : fnv(d, "\xff", 1);
            }
        } else {
            size_t w = type == T_REAL ? sizeof(double) : type == T_BOOL8 ? sizeof(bool) : sizeof(int);
            d = fnv(d, value, nvr * w);
        }
        in->set_digest = d;
    }
    if (type == T_REAL && in->stepping) {
        /* all-or-nothing: every reference must be a directly writable input */
        int all = 1;
        for (size_t i = 0; all && i < nvr; ++i)
            all = vr[i] < in->n_fast && in->fast_attr[vr[i]] && in->fast_settable[vr[i]];
        size_t i = 0;
        FastCursor cur = {0};
        int rejected = 0; /* a value the input does not accept: not finite or above its bound */
        while (all && i < nvr && fast_value(in, &cur, vr[i], NULL, &((const double *)value)[i])) {
            double v = ((const double *)value)[i];
            if (!(isfinite(v) && fabs(v) <= in->fast_bound[vr[i]])) rejected = 1;
            ++i;
        }
        fast_done(&cur);
        if (rejected && all && i == nvr) {
            /* the next step checks the inputs and rejects itself (FuzzySlave.do_step) */
            PyObject *no = py.BoolFromLong(0);
            PyObject *key = py.UnicodeFromString("_inputs_ok");
            if (!(no && key && py.SetAttr(in->slave, key, no) == 0)) all = 0; /* then the slave's set_real */
            if (no) py.DecRef(no);
            if (key) py.DecRef(key);
            py.ErrClear();
        }
        if (all && i == nvr) LEAVE(FCS_OK);
    }
    PyObject *m = type == T_REAL ? in->m_set_real : type == T_INTEGER ? in->m_set_integer : NULL;
    PyObject *owned = NULL;
    if (!m) m = owned = attr(in->slave, method);
    PyObject *vrs = m ? vr_list(&in->set_cache, vr, nvr) : NULL;
    PyObject *vals = vrs ? py.ListNew((fcs_ssize_t)nvr) : NULL;
    for (size_t i = 0; vals && i < nvr; ++i) {
        PyObject *v = NULL;
        switch (type) {
        case T_REAL: v = py.FloatFromDouble(((const double *)value)[i]); break;
        case T_INTEGER: v = py.LongFromLong(((const int *)value)[i]); break;
        case T_BOOLEAN: v = py.BoolFromLong(((const int *)value)[i] ? 1 : 0); break;
        case T_BOOL8: v = py.BoolFromLong(((const bool *)value)[i] ? 1 : 0); break;
        case T_STRING: {
            const char *s = ((const char *const *)value)[i];
            v = py.UnicodeFromString(s ? s : "");
            break;
        }
        }
        if (!v) {
            py.DecRef(vals);
            vals = NULL;
            break;
        }
        py.ListSetItem(vals, (fcs_ssize_t)i, v);
    }
    PyObject *r = vals ? py.CallFunctionObjArgs(m, vrs, vals, NULL) : NULL;
    if (owned) py.DecRef(owned);
    if (vals) py.DecRef(vals);
    if (!r) LEAVE(report_exception(in, fn_));
    py.DecRef(r);
    flush_log(in);
    LEAVE(FCS_OK);
}

/* ------------------------------------------------------------------ state */
static State *checked_state(Instance *in, const char *fn, void *s) {
    State *st = (State *)s;
    if (!st || st->magic != FCS_STATE_MAGIC) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: not an FMU state of this FMU", fn);
        return NULL;
    }
    return st;
}

static fcs_Status core_get_state(void *c, const char *fn, void **FMUstate) {
    ENTER(fn);
    if (!FMUstate) LEAVE(FCS_ERROR);
    PyObject *m = attr(in->slave, "_get_fmu_state");
    PyObject *obj = m ? py.CallFunctionObjArgs(m, NULL) : NULL;
    if (m) py.DecRef(m);
    if (!obj) LEAVE(report_exception(in, fn_));
    State *st = (State *)*FMUstate;
    if (st && st->magic == FCS_STATE_MAGIC) { /* overwrite the given state */
        clear_ref(&st->state);
        clear_ref(&st->bytes);
    } else {
        st = (State *)calloc(1, sizeof(State));
        if (!st) {
            py.DecRef(obj);
            LEAVE(FCS_ERROR);
        }
        st->magic = FCS_STATE_MAGIC;
    }
    st->state = obj;
    *FMUstate = st;
    flush_log(in);
    LEAVE(FCS_OK);
}

static fcs_Status core_set_state(void *c, const char *fn, void *FMUstate) {
    ENTER(fn);
    State *st = checked_state(in, fn_, FMUstate);
    if (!st) LEAVE(FCS_ERROR);
    forget_refusal(in);
    LEAVE(call_method(in, fn_, "_set_fmu_state", st->state, NULL, NULL));
}

static fcs_Status core_free_state(void *c, const char *fn, void **FMUstate) {
    ENTER(fn);
    if (!FMUstate || !*FMUstate) LEAVE(FCS_OK);
    State *st = checked_state(in, fn_, *FMUstate);
    if (!st) LEAVE(FCS_ERROR);
    clear_ref(&st->state);
    clear_ref(&st->bytes);
    st->magic = 0;
    free(st);
    *FMUstate = NULL;
    LEAVE(FCS_OK);
}

static fcs_Status core_state_size(void *c, const char *fn, void *FMUstate, size_t *size) {
    ENTER(fn);
    State *st = checked_state(in, fn_, FMUstate);
    if (!st || !size) LEAVE(FCS_ERROR);
    if (!st->bytes) {
        PyObject *m = attr(in->slave, "_fmu_state_to_bytes");
        st->bytes = m ? py.CallFunctionObjArgs(m, st->state, NULL) : NULL;
        if (m) py.DecRef(m);
        if (!st->bytes) LEAVE(report_exception(in, fn_));
    }
    char *buf;
    fcs_ssize_t n;
    if (py.BytesAsStringAndSize(st->bytes, &buf, &n) != 0) LEAVE(report_exception(in, fn_));
    *size = (size_t)n;
    LEAVE(FCS_OK);
}

static fcs_Status core_serialize(void *c, const char *size_fn, const char *fn, void *FMUstate,
                                 unsigned char serializedState[], size_t size) {
    size_t need = 0;
    fcs_Status s = core_state_size(c, size_fn, FMUstate, &need);
    if (s != FCS_OK) return s;
    ENTER(fn);
    State *st = (State *)FMUstate;
    if (size < need || !serializedState) {
        emitf(in, FCS_ERROR, "logStatusError", "%s: buffer of %zu bytes for a state of %zu", fn_, size, need);
        LEAVE(FCS_ERROR);
    }
    char *buf;
    fcs_ssize_t n;
    if (py.BytesAsStringAndSize(st->bytes, &buf, &n) != 0) LEAVE(report_exception(in, fn_));
    memcpy(serializedState, buf, (size_t)n);
    LEAVE(FCS_OK);
}

static fcs_Status core_deserialize(void *c, const char *fn, const unsigned char serializedState[], size_t size,
                                   void **FMUstate) {
    ENTER(fn);
    if (!FMUstate || (!serializedState && size)) LEAVE(FCS_ERROR);
    PyObject *bytes = py.BytesFromStringAndSize((const char *)serializedState, (fcs_ssize_t)size);
    PyObject *m = bytes ? attr(in->slave, "_fmu_state_from_bytes") : NULL;
    PyObject *obj = m ? py.CallFunctionObjArgs(m, bytes, NULL) : NULL;
    if (m) py.DecRef(m);
    if (bytes) py.DecRef(bytes);
    if (!obj) LEAVE(report_exception(in, fn_));
    State *st = (State *)calloc(1, sizeof(State));
    if (!st) {
        py.DecRef(obj);
        LEAVE(FCS_ERROR);
    }
    st->magic = FCS_STATE_MAGIC;
    st->state = obj;
    *FMUstate = st;
    LEAVE(FCS_OK);
}

/* ------------------------------------------------------------------ stepping */
/* slave.do_step(t, h): FCS_OK, or FCS_DISCARD when the slave refuses the step (or asks to stop). */
static fcs_Status core_do_step(void *c, const char *fn, double t, double h) {
    ENTER(fn);
    PyObject *pt = py.FloatFromDouble(t);
    PyObject *ph = py.FloatFromDouble(h);
    PyObject *r = (pt && ph) ? py.CallFunctionObjArgs(in->m_do_step, pt, ph, NULL) : NULL;
    if (pt) py.DecRef(pt);
    if (ph) py.DecRef(ph);
    if (!r) LEAVE(report_exception(in, fn_));
    int ok = py.ObjectIsTrue(r);
    py.DecRef(r);
    if (ok < 0) LEAVE(report_exception(in, fn_));
    flush_log(in);
    uint64_t digest = in->set_digest;
    in->set_digest = FCS_FNV_OFFSET;
    if (!ok) {
        if (in->refused && in->refused_t == t && in->refused_h == h && in->refused_digest == digest &&
            !in->cannot_go_on) {
            in->cannot_go_on = 1;
            emitf(in, FCS_ERROR, "logStatusError",
                  "%s: the step from t = %.9g s (h = %.9g s) was refused again from the same state with the same "
                  "inputs, so it cannot succeed: the FMU ends the simulation (%s)", fn_, t, h,
                  strcmp(in->api, "fmi3") ? "fmi2Terminated = fmi2True" : "terminateSimulation = fmi3True");
        }
        in->refused = 1;
        in->refused_t = t;
        in->refused_h = h;
        in->refused_digest = digest;
        LEAVE(FCS_DISCARD);
    }
    in->refused = 0;
    in->last_time = t + h;
    LEAVE(FCS_OK);
}

/* slave.stop_requested: has a step asked the master to end the simulation? */
static fcs_Status core_stop_requested(void *c, const char *fn, int *value) {
    ENTER(fn);
    if (!value) LEAVE(FCS_ERROR);
    PyObject *flag = attr(in->slave, "stop_requested");
    if (!flag) {
        py.ErrClear();
        *value = 0;
        LEAVE(FCS_OK);
    }
    int t = py.ObjectIsTrue(flag);
    py.DecRef(flag);
    if (t < 0) LEAVE(report_exception(in, fn_));
    *value = t ? 1 : 0;
    LEAVE(FCS_OK);
}

#endif
