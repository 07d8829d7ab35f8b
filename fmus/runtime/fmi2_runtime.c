/*
 * fuzzycosim FMU runtime: the FMI 2.0 co-simulation C API over a Python slave class.
 *
 * One binary per FMU (binaries/<platform>/<modelIdentifier>.so|.dll, SONAME = that
 * file name), compiled from this file by `fuzzycosim build`. The slave is a Python
 * object of the FMU's class (pythonfmu's Fmi2Slave API); this layer marshals the FMI
 * calls to its methods and reports the outcome as an FMI status.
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
 *   A Python exception in any call gives fmi2Error, with the exception's type, message
 *   and innermost frame in the instance's log; a slave's do_step that returns False
 *   gives fmi2Discard. fmi2Fatal is returned only when the interpreter cannot be used.
 *   A KeyboardInterrupt raised while the FMU runs in a Python host is handed back to the
 *   host (PyErr_SetInterrupt) and the call returns fmi2Error.
 *
 * Threads
 *   Every call takes the GIL with PyGILState_Ensure, so instances may be driven from
 *   any host thread (one thread per instance at a time, as FMI requires).
 *
 * Logging
 *   Messages the slave queues (Fmi2Slave.log) are passed to the logger callback of the
 *   instance that produced them after each call; messages of status fmi2Error and above
 *   always, others when logging is on and their category is enabled.
 */
#include <errno.h>
#include <stdarg.h>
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

#include "fmi2Functions.h"
#include "pyapi.h"

#define FCS_MAGIC 0x46435331u       /* "FCS1": a live instance */
#define FCS_STATE_MAGIC 0x46435353u /* "FCSS": an FMU state */
#define FCS_MAX_PATH 8192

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
    fmi2ValueReference *vr;
    size_t n, cap;
    PyObject *list;
} VrCache;

typedef struct {
    unsigned magic;
    char *name;
    char resources[FCS_MAX_PATH];
    Config cfg;
    const fmi2CallbackFunctions *cb;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    char **categories; /* enabled categories; NULL: all */
    size_t n_categories;
    int visible;
    PyObject *runtime; /* the bootstrap module */
    PyObject *cls;
    PyObject *slave;
    PyObject *m_do_step, *m_get_real, *m_set_real, *m_get_integer, *m_set_integer;
    PyObject *log_queue;
    VrCache get_cache, set_cache;
    PyObject *strings; /* keeps the strings of the last fmi2GetString alive */
    double last_time;
    /* fast path (slave.fmi_fast_access): Real variables read and written directly while stepping */
    size_t n_fast;
    PyObject **fast_attr; /* attribute name per value reference (NULL: not direct) */
    long *fast_flat;      /* -1 float attribute, >= 0 index into a float64 array */
    char *fast_settable;
    int stepping; /* slave.fmi_fast_ready() after the last lifecycle call */
} Instance;

typedef struct {
    unsigned magic;
    PyObject *state;
    PyObject *bytes; /* serialized form, made by fmi2SerializedFMUstateSize */
} State;

static void emit(Instance *in, fmi2Status status, const char *category, const char *msg) {
    if (!in->logger) return;
    if (status < fmi2Error) {
        if (!in->logging_on) return;
        if (in->categories) {
            int on = 0;
            for (size_t i = 0; i < in->n_categories; ++i)
                if (!strcmp(in->categories[i], category) || !strcmp(in->categories[i], "logAll")) on = 1;
            if (!on) return;
        }
    }
    /* the message is a printf format for the host: escape '%' */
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
    in->logger(in->env, in->name, status, category, buf);
    free(buf);
}

static void emitf(Instance *in, fmi2Status status, const char *category, const char *fmt, ...) {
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
            if (cat && msg) emit(in, (fmi2Status)status, cat, msg);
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
static fmi2Status report_exception(Instance *in, const char *function) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.ErrFetch(&type, &value, &tb);
    if (!type) return fmi2Error;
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
        emitf(in, fmi2Error, "logStatusError", "%s: interrupted; the interrupt is handed back to the host", function);
        py.ErrSetInterrupt();
        return fmi2Error;
    }
    emitf(in, fmi2Error, "logStatusError", "%s: %s", function, text);
    return fmi2Error;
}

static Instance *checked(fmi2Component c) {
    Instance *in = (Instance *)c;
    return (in && in->magic == FCS_MAGIC) ? in : NULL;
}

#define ENTER(fn)                   \
    Instance *in = checked(c);      \
    if (!in) return fmi2Error;      \
    int gil_ = py.GILStateEnsure(); \
    const char *fn_ = fn;           \
    (void)fn_
#define LEAVE(st)                  \
    do {                           \
        fmi2Status s_ = (st);      \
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
    }
    if (n <= 0 || !in->fast_attr || !in->fast_flat || !in->fast_settable) {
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
        long f = flat ? py.LongAsLong(flat) : -2;
        if (name && f >= -1) {
            in->fast_attr[i] = name;
            name = NULL;
            in->fast_flat[i] = f;
            in->fast_settable[i] = set && py.ObjectIsTrue(set) > 0;
        }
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
static int fast_value(Instance *in, fmi2ValueReference vr, double *value_out, const double *value_in) {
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
    PyObject *arr = py.GetAttr(in->slave, in->fast_attr[vr]);
    if (!arr) {
        py.ErrClear();
        return 0;
    }
    fcs_Py_buffer view;
    int ok = 0;
    if (py.GetBuffer(arr, &view, FCS_PyBUF_FORMAT | (value_in ? FCS_PyBUF_WRITABLE : 0)) == 0) {
        const char *fmt = view.format ? view.format : "B";
        if (fmt[0] == '<' || fmt[0] == '=' || fmt[0] == '@') fmt++;
        if (view.itemsize == (fcs_ssize_t)sizeof(double) && fmt[0] == 'd' && fmt[1] == '\0' &&
            (flat + 1) * (fcs_ssize_t)sizeof(double) <= view.len) {
            if (value_in) ((double *)view.buf)[flat] = *value_in;
            else *value_out = ((double *)view.buf)[flat];
            ok = 1;
        }
        py.BufferRelease(&view);
    }
    py.DecRef(arr);
    py.ErrClear();
    return ok;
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
    int ok = kwargs && args && name && res && vis && py.DictSetItemString(kwargs, "instance_name", name) == 0 &&
             py.DictSetItemString(kwargs, "resources", res) == 0 &&
             py.DictSetItemString(kwargs, "visible", vis) == 0;
    if (ok) {
        in->slave = py.Call(in->cls, args, kwargs);
        ok = in->slave != NULL;
    }
    if (kwargs) py.DecRef(kwargs);
    if (args) py.DecRef(args);
    if (name) py.DecRef(name);
    if (res) py.DecRef(res);
    if (vis) py.DecRef(vis);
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

/* ------------------------------------------------------------------ FMI: common */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackLogger log = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
#define FAIL(...)                                                                  \
    do {                                                                           \
        char m_[6000];                                                             \
        snprintf(m_, sizeof m_, __VA_ARGS__);                                      \
        if (log) log(env, name, fmi2Error, "logStatusError", "%s", m_);            \
        else fprintf(stderr, "fmi2Instantiate %s: %s\n", name, m_);                \
        goto fail;                                                                 \
    } while (0)
    char err[6000] = "";
    Instance *in = (Instance *)calloc(1, sizeof(Instance));
    if (!in) return NULL;
    in->name = (char *)malloc(strlen(name) + 1);
    if (!in->name) {
        free(in);
        return NULL;
    }
    strcpy(in->name, name);
    in->logger = log;
    in->env = env;
    in->cb = functions;
    in->logging_on = loggingOn ? 1 : 0;
    in->visible = visible ? 1 : 0;
    if (fmuType != fmi2CoSimulation) FAIL("this FMU supports co-simulation only");
    if (fmuResourceLocation && *fmuResourceLocation) {
        if (!uri_to_path(fmuResourceLocation, in->resources, sizeof in->resources))
            FAIL("invalid resource location %s", fmuResourceLocation);
    } else if (!own_resources(in->resources, sizeof in->resources)) {
        FAIL("no resource location given and the FMU's own folder cannot be found");
    }
    if (!read_config(in->resources, &in->cfg, err, sizeof err)) FAIL("%s", err);
    if (fmuGUID && in->cfg.guid[0] && strcmp(fmuGUID, in->cfg.guid) != 0)
        FAIL("GUID %s does not match this FMU's %s", fmuGUID, in->cfg.guid);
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
                report_exception(in, "fmi2Instantiate");
                in->magic = 0;
            } else if (err[0]) {
                emitf(in, fmi2Error, "logStatusError", "fmi2Instantiate: %s", err);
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

void fmi2FreeInstance(fmi2Component c) {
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
    free_categories(in);
    in->magic = 0;
    free(in->name);
    free(in);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *in = checked(c);
    if (!in) return fmi2Error;
    in->logging_on = loggingOn ? 1 : 0;
    free_categories(in);
    if (nCategories > 0 && categories) {
        in->categories = (char **)calloc(nCategories, sizeof(char *));
        if (!in->categories) return fmi2Error;
        for (size_t i = 0; i < nCategories; ++i) {
            const char *s = categories[i] ? categories[i] : "";
            in->categories[i] = (char *)malloc(strlen(s) + 1);
            if (in->categories[i]) strcpy(in->categories[i], s);
            else in->categories[i] = NULL;
            in->n_categories = i + 1;
            if (!in->categories[i]) return fmi2Error;
        }
    }
    return fmi2OK;
}

/* Call slave.<method>(*args) and map the outcome (GIL held). */
static fmi2Status call_method(Instance *in, const char *function, const char *method, PyObject *a, PyObject *b,
                              PyObject *d) {
    PyObject *m = attr(in->slave, method);
    PyObject *r = m ? py.CallFunctionObjArgs(m, a, b, d, NULL) : NULL;
    if (m) py.DecRef(m);
    if (!r) {
        fmi2Status st = report_exception(in, function);
        update_stepping(in);
        return st;
    }
    py.DecRef(r);
    flush_log(in);
    update_stepping(in);
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER("fmi2SetupExperiment");
    PyObject *t0 = py.FloatFromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? py.FloatFromDouble(stopTime) : (py.IncRef(py.None), py.None);
    PyObject *tol = toleranceDefined ? py.FloatFromDouble(tolerance) : (py.IncRef(py.None), py.None);
    in->last_time = startTime;
    fmi2Status s = call_method(in, fn_, "setup_experiment", t0, t1, tol);
    py.DecRef(t0);
    py.DecRef(t1);
    py.DecRef(tol);
    LEAVE(s);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode");
    LEAVE(call_method(in, fn_, "enter_initialization_mode", NULL, NULL, NULL));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode");
    LEAVE(call_method(in, fn_, "exit_initialization_mode", NULL, NULL, NULL));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate");
    LEAVE(call_method(in, fn_, "terminate", NULL, NULL, NULL));
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset");
    drop_slave(in);
    if (!make_slave(in)) {
        fmi2Status s = report_exception(in, fn_);
        drop_slave(in);
        LEAVE(s == fmi2OK ? fmi2Error : s);
    }
    flush_log(in);
    update_stepping(in);
    LEAVE(fmi2OK);
}

/* ------------------------------------------------------------------ FMI: values */
/* The Python list of value references, reused while the host asks for the same ones. */
static PyObject *vr_list(VrCache *vc, const fmi2ValueReference vr[], size_t n) {
    if (vc->list && vc->n == n && (n == 0 || memcmp(vc->vr, vr, n * sizeof *vr) == 0)) return vc->list;
    clear_ref(&vc->list);
    if (n > vc->cap) {
        fmi2ValueReference *p = (fmi2ValueReference *)realloc(vc->vr, n * sizeof *vr);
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

static int nvr_ok(Instance *in, const char *fn, const fmi2ValueReference vr[], size_t nvr, const void *value) {
    if (nvr > 0 && (!vr || !value)) {
        emitf(in, fmi2Error, "logStatusError", "%s: null array for %zu values", fn, nvr);
        return 0;
    }
    return 1;
}

typedef enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING } VType;

static fmi2Status get_values(fmi2Component c, const char *fn, const char *method, VType type,
                             const fmi2ValueReference vr[], size_t nvr, void *value) {
    ENTER(fn);
    if (!nvr_ok(in, fn_, vr, nvr, value)) LEAVE(fmi2Error);
    if (nvr == 0) LEAVE(fmi2OK);
    if (type == T_REAL && in->stepping) {
        size_t i = 0;
        while (i < nvr && fast_value(in, vr[i], &((fmi2Real *)value)[i], NULL)) ++i;
        if (i == nvr) LEAVE(fmi2OK);
    }
    PyObject *m = type == T_REAL ? in->m_get_real : type == T_INTEGER ? in->m_get_integer : NULL;
    PyObject *owned = NULL;
    if (!m) m = owned = attr(in->slave, method);
    PyObject *vrs = m ? vr_list(&in->get_cache, vr, nvr) : NULL;
    PyObject *r = vrs ? py.CallFunctionObjArgs(m, vrs, NULL) : NULL;
    if (owned) py.DecRef(owned);
    if (!r) LEAVE(report_exception(in, fn_));
    fcs_ssize_t n = py.SequenceSize(r);
    fmi2Status st = fmi2OK;
    if (n != (fcs_ssize_t)nvr) {
        py.ErrClear();
        emitf(in, fmi2Error, "logStatusError", "%s: the slave returned %ld values for %zu references", fn_, (long)n,
              nvr);
        st = fmi2Error;
    }
    PyObject *keep = NULL;
    if (st == fmi2OK && type == T_STRING) {
        keep = py.ListNew((fcs_ssize_t)nvr);
        if (!keep) st = fmi2Error;
    }
    for (size_t i = 0; st == fmi2OK && i < nvr; ++i) {
        PyObject *item = py.SequenceGetItem(r, (fcs_ssize_t)i);
        if (!item) {
            st = report_exception(in, fn_);
            break;
        }
        switch (type) {
        case T_REAL: ((fmi2Real *)value)[i] = py.FloatAsDouble(item); break;
        case T_INTEGER: ((fmi2Integer *)value)[i] = (fmi2Integer)py.LongAsLong(item); break;
        case T_BOOLEAN: ((fmi2Boolean *)value)[i] = py.ObjectIsTrue(item) > 0 ? fmi2True : fmi2False; break;
        case T_STRING: {
            const char *s = py.UnicodeAsUTF8AndSize(item, NULL);
            ((fmi2String *)value)[i] = s;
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
        if (st == fmi2OK) {
            clear_ref(&in->strings);
            in->strings = keep;
        } else {
            py.DecRef(keep);
        }
    }
    if (st == fmi2OK) flush_log(in);
    LEAVE(st);
}

static fmi2Status set_values(fmi2Component c, const char *fn, const char *method, VType type,
                             const fmi2ValueReference vr[], size_t nvr, const void *value) {
    ENTER(fn);
    if (!nvr_ok(in, fn_, vr, nvr, value)) LEAVE(fmi2Error);
    if (nvr == 0) LEAVE(fmi2OK);
    if (type == T_REAL && in->stepping) {
        /* all-or-nothing: every reference must be a directly writable input */
        int all = 1;
        for (size_t i = 0; all && i < nvr; ++i)
            all = vr[i] < in->n_fast && in->fast_attr[vr[i]] && in->fast_settable[vr[i]];
        size_t i = 0;
        while (all && i < nvr && fast_value(in, vr[i], NULL, &((const fmi2Real *)value)[i])) ++i;
        if (all && i == nvr) LEAVE(fmi2OK);
    }
    PyObject *m = type == T_REAL ? in->m_set_real : type == T_INTEGER ? in->m_set_integer : NULL;
    PyObject *owned = NULL;
    if (!m) m = owned = attr(in->slave, method);
    PyObject *vrs = m ? vr_list(&in->set_cache, vr, nvr) : NULL;
    PyObject *vals = vrs ? py.ListNew((fcs_ssize_t)nvr) : NULL;
    for (size_t i = 0; vals && i < nvr; ++i) {
        PyObject *v = NULL;
        switch (type) {
        case T_REAL: v = py.FloatFromDouble(((const fmi2Real *)value)[i]); break;
        case T_INTEGER: v = py.LongFromLong(((const fmi2Integer *)value)[i]); break;
        case T_BOOLEAN: v = py.BoolFromLong(((const fmi2Boolean *)value)[i] ? 1 : 0); break;
        case T_STRING: {
            const char *s = ((const fmi2String *)value)[i];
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
    LEAVE(fmi2OK);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return get_values(c, "fmi2GetReal", "get_real", T_REAL, vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_values(c, "fmi2GetInteger", "get_integer", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_values(c, "fmi2GetBoolean", "get_boolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    return get_values(c, "fmi2GetString", "get_string", T_STRING, vr, nvr, (void *)value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_values(c, "fmi2SetReal", "set_real", T_REAL, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_values(c, "fmi2SetInteger", "set_integer", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_values(c, "fmi2SetBoolean", "set_boolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    return set_values(c, "fmi2SetString", "set_string", T_STRING, vr, nvr, (const void *)value);
}

/* ------------------------------------------------------------------ FMI: state */
static State *checked_state(Instance *in, const char *fn, fmi2FMUstate s) {
    State *st = (State *)s;
    if (!st || st->magic != FCS_STATE_MAGIC) {
        emitf(in, fmi2Error, "logStatusError", "%s: not an FMU state of this FMU", fn);
        return NULL;
    }
    return st;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER("fmi2GetFMUstate");
    if (!FMUstate) LEAVE(fmi2Error);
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
            LEAVE(fmi2Error);
        }
        st->magic = FCS_STATE_MAGIC;
    }
    st->state = obj;
    *FMUstate = st;
    flush_log(in);
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER("fmi2SetFMUstate");
    State *st = checked_state(in, fn_, FMUstate);
    if (!st) LEAVE(fmi2Error);
    LEAVE(call_method(in, fn_, "_set_fmu_state", st->state, NULL, NULL));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER("fmi2FreeFMUstate");
    if (!FMUstate || !*FMUstate) LEAVE(fmi2OK);
    State *st = checked_state(in, fn_, *FMUstate);
    if (!st) LEAVE(fmi2Error);
    clear_ref(&st->state);
    clear_ref(&st->bytes);
    st->magic = 0;
    free(st);
    *FMUstate = NULL;
    LEAVE(fmi2OK);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER("fmi2SerializedFMUstateSize");
    State *st = checked_state(in, fn_, FMUstate);
    if (!st || !size) LEAVE(fmi2Error);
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
    LEAVE(fmi2OK);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    size_t need = 0;
    fmi2Status s = fmi2SerializedFMUstateSize(c, FMUstate, &need);
    if (s != fmi2OK) return s;
    ENTER("fmi2SerializeFMUstate");
    State *st = (State *)FMUstate;
    if (size < need || !serializedState) {
        emitf(in, fmi2Error, "logStatusError", "%s: buffer of %zu bytes for a state of %zu", fn_, size, need);
        LEAVE(fmi2Error);
    }
    char *buf;
    fcs_ssize_t n;
    if (py.BytesAsStringAndSize(st->bytes, &buf, &n) != 0) LEAVE(report_exception(in, fn_));
    memcpy(serializedState, buf, (size_t)n);
    LEAVE(fmi2OK);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ENTER("fmi2DeSerializeFMUstate");
    if (!FMUstate || (!serializedState && size)) LEAVE(fmi2Error);
    PyObject *bytes = py.BytesFromStringAndSize(serializedState, (fcs_ssize_t)size);
    PyObject *m = bytes ? attr(in->slave, "_fmu_state_from_bytes") : NULL;
    PyObject *obj = m ? py.CallFunctionObjArgs(m, bytes, NULL) : NULL;
    if (m) py.DecRef(m);
    if (bytes) py.DecRef(bytes);
    if (!obj) LEAVE(report_exception(in, fn_));
    State *st = (State *)calloc(1, sizeof(State));
    if (!st) {
        py.DecRef(obj);
        LEAVE(fmi2Error);
    }
    st->magic = FCS_STATE_MAGIC;
    st->state = obj;
    *FMUstate = st;
    LEAVE(fmi2OK);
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
    ENTER("fmi2DoStep");
    PyObject *t = py.FloatFromDouble(currentCommunicationPoint);
    PyObject *h = py.FloatFromDouble(communicationStepSize);
    PyObject *r = (t && h) ? py.CallFunctionObjArgs(in->m_do_step, t, h, NULL) : NULL;
    if (t) py.DecRef(t);
    if (h) py.DecRef(h);
    if (!r) LEAVE(report_exception(in, fn_));
    int ok = py.ObjectIsTrue(r);
    py.DecRef(r);
    if (ok < 0) LEAVE(report_exception(in, fn_));
    flush_log(in);
    if (!ok) LEAVE(fmi2Discard);
    in->last_time = currentCommunicationPoint + communicationStepSize;
    LEAVE(fmi2OK);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *in = checked(c);
    if (in) emit(in, fmi2Error, "logStatusError", "fmi2CancelStep: steps are never asynchronous in this FMU");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *in = checked(c);
    if (!in || !value) return fmi2Error;
    if (s == fmi2DoStepStatus) { /* no asynchronous steps: never pending */
        *value = fmi2OK;
        return fmi2OK;
    }
    emitf(in, fmi2Error, "logStatusError", "fmi2GetStatus: status kind %d has no status value", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *in = checked(c);
    if (!in || !value) return fmi2Error;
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
    if (in) emitf(in, fmi2Error, "logStatusError", "fmi2GetIntegerStatus: status kind %d has no integer value", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated) {
        Instance *in = checked(c);
        if (in) emitf(in, fmi2Error, "logStatusError", "fmi2GetBooleanStatus: status kind %d has no boolean value",
                      (int)s);
        return fmi2Discard;
    }
    ENTER("fmi2GetBooleanStatus");
    if (!value) LEAVE(fmi2Error);
    /* a slave asks the master to stop by setting stop_requested */
    PyObject *flag = attr(in->slave, "stop_requested");
    if (!flag) {
        py.ErrClear();
        *value = fmi2False;
        LEAVE(fmi2OK);
    }
    int t = py.ObjectIsTrue(flag);
    py.DecRef(flag);
    if (t < 0) LEAVE(report_exception(in, fn_));
    *value = t ? fmi2True : fmi2False;
    LEAVE(fmi2OK);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *in = checked(c);
    if (!in || !value) return fmi2Error;
    if (s == fmi2PendingStatus) {
        *value = "";
        return fmi2OK;
    }
    emitf(in, fmi2Error, "logStatusError", "fmi2GetStringStatus: status kind %d has no string value", (int)s);
    return fmi2Discard;
}
