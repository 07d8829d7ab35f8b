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
 *   such as numpy resolve against it) and initializes it without signal handlers, with
 *   its home and module search path set through the C API (Py_SetPythonHome, then
 *   site.addsitedir per package folder; the host's environment is neither read by that
 *   interpreter nor changed). Which interpreter (find_python):
 *     1. the Python executable named by the environment variable FUZZYCOSIM_PYTHON, if set
 *        (and only it);
 *     2. the one recorded at build time in resources/runtime.cfg, if its libpython, home
 *        and package folders are all still there;
 *     3. python3, python3.X (newest first) and python on PATH (on Windows also the py
 *        launcher and the PythonCore registry keys), the first that is at least
 *        python_requires (runtime.cfg) and imports every package of
 *        resources/requirements.txt.
 *   A candidate is asked (posix_spawn / CreateProcess with an argument vector, no shell)
 *   for its version, libpython, home and sys.path and which requirements it lacks; when
 *   none is usable, fmi2Instantiate fails naming each one tried and why. The interpreter
 *   is never finalized: one the runtime did not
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
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#include <fcntl.h>
#include <pthread.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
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
static int lock(char *why, size_t whylen) {
    char name[64];
    snprintf(name, sizeof name, "Local\\fuzzycosim-runtime-%lu", (unsigned long)GetCurrentProcessId());
    g_mutex = CreateMutexA(NULL, FALSE, name);
    if (g_mutex) WaitForSingleObject(g_mutex, INFINITE);
    else snprintf(why, whylen, "the process-wide start-up lock cannot be taken (error %lu); the interpreter is "
                  "started without it", (unsigned long)GetLastError());
    return g_mutex != NULL;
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
#else
/* Starting the interpreter must be serialized across every FMU library of the process
 * (each has its own statics). The process-wide lock is a Linux abstract socket address
 * named after the process: binding it takes the lock, closing the socket releases it,
 * and the kernel releases it when the process ends however it ends (no file, nothing
 * left behind, nothing a later process with the same pid can find). The local mutex
 * orders this library's own threads. lock() returns 0 (with the reason in `why`) when
 * the process-wide part cannot be had: the start then goes on under the local mutex. */
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_sock = -1;
static int lock(char *why, size_t whylen) {
    pthread_mutex_lock(&g_lock);
    struct sockaddr_un a;
    memset(&a, 0, sizeof a);
    a.sun_family = AF_UNIX;
    int n = snprintf(a.sun_path + 1, sizeof a.sun_path - 1, "fuzzycosim-runtime-%ld", (long)getpid());
    socklen_t len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + (size_t)n);
    for (;;) {
        int sock = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (sock < 0) break;
        if (bind(sock, (struct sockaddr *)&a, len) == 0) {
            g_sock = sock;
            return 1;
        }
        int e = errno;
        close(sock);
        if (e != EADDRINUSE) {
            errno = e;
            break;
        }
        struct timespec ms = {0, 1000000}; /* another FMU library of this process starts it */
        nanosleep(&ms, NULL);
    }
    snprintf(why, whylen, "the process-wide start-up lock cannot be taken (%s); the interpreter is started "
             "without it", strerror(errno));
    return 0;
}
static void unlock(void) {
    if (g_sock >= 0) {
        close(g_sock);
        g_sock = -1;
    }
    pthread_mutex_unlock(&g_lock);
}
static void *lib_open_global(const char *path) { return dlopen(path, RTLD_NOW | RTLD_GLOBAL); }
static void *lib_sym(void *lib, const char *name) { return dlsym(lib, name); }
static const char *lib_error(void) {
    const char *e = dlerror();
    return e ? e : "unknown error";
}
static void *find_loaded_python(void) {
    return dlsym(RTLD_DEFAULT, "Py_IsInitialized") ? RTLD_DEFAULT : NULL;
}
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
    char requires[16]; /* python_requires: the oldest Python the FMU's code runs on */
    char version[16];  /* python_version */
    char missing[1024]; /* python_missing: requirements a queried Python cannot import */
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
    else if (!strcmp(k, "python_requires")) SETF(requires);
    else if (!strcmp(k, "python_version")) SETF(version);
    else if (!strcmp(k, "python_missing")) SETF(missing);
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

/* ------------------------------------------------------------------ finding an interpreter */
/* The query a candidate Python answers (any Python version can run it): its version; if it
 * is recent enough, its libpython, home and module search path, and the requirements of
 * resources/requirements.txt (argv[2]) it cannot import. argv[1]: the oldest usable version. */
static const char fcs_query_script[] =
    "import os,sys\n"
    "v=sys.version_info\n"
    "print('python_version=%d.%d'%(v[0],v[1]))\n"
    "if tuple(v[:2])<tuple(int(x) for x in sys.argv[1].split('.')):sys.exit(0)\n"
    "import sysconfig as s,importlib,re\n"
    "d=s.get_config_var('LIBDIR') or ''\n"
    "n=[s.get_config_var(k) for k in ('INSTSONAME','LDLIBRARY')]\n"
    "if os.name=='nt':n=['python%d%d.dll'%(v[0],v[1])]\n"
    "c=[os.path.join(p,x) for x in n if x for p in (d,os.path.join(sys.base_prefix,'lib'),sys.base_prefix)]\n"
    "c=[x for x in c if os.path.isfile(x)]\n"
    "print('python_library='+(c[0] if c else ''))\n"
    "print('python_home='+sys.base_prefix)\n"
    "print('python_path='+os.pathsep.join(p for p in sys.path if p))\n"
    "m=[]\n"
    "try:\n"
    " f=open(sys.argv[2]);r=[re.split(r'[<>=!~;\\[ ]',x.split('#')[0].strip())[0] for x in f];f.close()\n"
    "except OSError:r=[]\n"
    "for x in r:\n"
    " if not x:continue\n"
    " try:importlib.import_module(x.replace('-','_'))\n"
    " except Exception:m.append(x)\n"
    "print('python_missing='+' '.join(m))\n";

#define FCS_OUT_MAX (sizeof(((Config *)0)->path) + 4 * FCS_MAX_PATH)

#ifdef _WIN32
/* One argument of a Windows command line, quoted as the C runtime parses it. */
static void win_quote(char *o, size_t cap, size_t *len, const char *a) {
#define PUT(ch) do { if (*len + 1 < cap) o[(*len)++] = (ch); } while (0)
    PUT('"');
    for (const char *p = a;; ++p) {
        size_t bs = 0;
        while (*p == '\\') ++p, ++bs;
        if (!*p) {
            for (size_t i = 0; i < 2 * bs; ++i) PUT('\\');
            break;
        }
        if (*p == '"') {
            for (size_t i = 0; i < 2 * bs + 1; ++i) PUT('\\');
        } else {
            for (size_t i = 0; i < bs; ++i) PUT('\\');
        }
        PUT(*p);
    }
    PUT('"');
    PUT(' ');
    o[*len] = '\0';
#undef PUT
}

/* Run argv[0] with argv (no shell), its standard output into `out`; 1 when it ran and exited 0. */
static int run_capture(char *const argv[], char *out, size_t outlen) {
    size_t cap = 2 * sizeof fcs_query_script + 4 * FCS_MAX_PATH, len = 0;
    char *cmd = (char *)malloc(cap);
    if (!cmd) return 0;
    cmd[0] = '\0';
    for (int i = 0; argv[i]; ++i) win_quote(cmd, cap, &len, argv[i]);
    SECURITY_ATTRIBUTES sa = {sizeof sa, NULL, TRUE};
    HANDLE rd = NULL, wr = NULL;
    if (!CreatePipe(&rd, &wr, &sa, 0)) {
        free(cmd);
        return 0;
    }
    SetHandleInformation(rd, HANDLE_FLAG_INHERIT, 0);
    STARTUPINFOA si;
    PROCESS_INFORMATION pi;
    memset(&si, 0, sizeof si);
    memset(&pi, 0, sizeof pi);
    si.cb = sizeof si;
    si.dwFlags = STARTF_USESTDHANDLES;
    si.hStdOutput = wr;
    si.hStdInput = si.hStdError = INVALID_HANDLE_VALUE;
    BOOL ok = CreateProcessA(strchr(argv[0], '\\') ? argv[0] : NULL, cmd, NULL, NULL, TRUE, CREATE_NO_WINDOW, NULL,
                             NULL, &si, &pi);
    free(cmd);
    CloseHandle(wr);
    size_t n = 0;
    if (ok) {
        DWORD got;
        while (n + 1 < outlen && ReadFile(rd, out + n, (DWORD)(outlen - 1 - n), &got, NULL) && got) n += got;
    }
    out[n] = '\0';
    CloseHandle(rd);
    if (!ok) return 0;
    DWORD code = 1;
    WaitForSingleObject(pi.hProcess, INFINITE);
    GetExitCodeProcess(pi.hProcess, &code);
    CloseHandle(pi.hProcess);
    CloseHandle(pi.hThread);
    return code == 0;
}
static int is_executable(const char *p) {
    DWORD a = GetFileAttributesA(p);
    return a != INVALID_FILE_ATTRIBUTES && !(a & FILE_ATTRIBUTE_DIRECTORY);
}
static int is_file(const char *p) { return is_executable(p); }
static int is_dir(const char *p) {
    DWORD a = GetFileAttributesA(p);
    return a != INVALID_FILE_ATTRIBUTES && (a & FILE_ATTRIBUTE_DIRECTORY);
}
static void real_path(const char *p, char *out, size_t n) {
    if (!GetFullPathNameA(p, (DWORD)n, out, NULL)) snprintf(out, n, "%s", p);
}
#define FCS_PATHSEP ';'
#define FCS_EXE_SUFFIX ".exe"
#else
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
extern char **environ;

/* Run argv[0] with argv (no shell), its standard output into `out`; 1 when it ran and exited 0. */
static int run_capture(char *const argv[], char *out, size_t outlen) {
    int fd[2];
    out[0] = '\0';
    if (pipe2(fd, O_CLOEXEC) != 0) return 0;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 1);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid;
    int rc = posix_spawn(&pid, argv[0], &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(fd[1]);
    size_t n = 0;
    if (rc == 0) {
        for (;;) {
            ssize_t got = n + 1 < outlen ? read(fd[0], out + n, outlen - 1 - n) : 0;
            if (got < 0 && errno == EINTR) continue;
            if (got <= 0) break;
            n += (size_t)got;
        }
    }
    out[n] = '\0';
    close(fd[0]);
    if (rc != 0) return 0;
    int st = 0;
    while (waitpid(pid, &st, 0) < 0) {
        if (errno != EINTR) return 1; /* the host reaps its children itself: judge by the output */
    }
    return WIFEXITED(st) && WEXITSTATUS(st) == 0;
}
static int is_executable(const char *p) {
    struct stat s;
    return stat(p, &s) == 0 && S_ISREG(s.st_mode) && access(p, X_OK) == 0;
}
static int is_file(const char *p) {
    struct stat s;
    return stat(p, &s) == 0 && S_ISREG(s.st_mode);
}
static int is_dir(const char *p) {
    struct stat s;
    return stat(p, &s) == 0 && S_ISDIR(s.st_mode);
}
static void real_path(const char *p, char *out, size_t n) {
    char buf[PATH_MAX];
    snprintf(out, n, "%s", realpath(p, buf) ? buf : p);
}
#define FCS_PATHSEP ':'
#define FCS_EXE_SUFFIX ""
#endif

static int version_ok(const char *have, const char *need) {
    int a = 0, b = 0, x = 0, y = 0;
    if (sscanf(have, "%d.%d", &a, &b) != 2) return 0;
    if (sscanf(need, "%d.%d", &x, &y) != 2) x = 3, y = 8;
    return a > x || (a == x && b >= y);
}

/* Ask the Python `argv` (argv[0] its executable, further arguments before the script's)
 * for its interpreter; 1 with c->library/home/path set when it can run this FMU, else 0
 * with the reason in `why`. */
static int query_python(const char *const pre[], const char *resources, Config *c, char *why, size_t whylen) {
    char reqs[FCS_MAX_PATH + 32];
    snprintf(reqs, sizeof reqs, "%s/requirements.txt", resources);
    const char *need = c->requires[0] ? c->requires : "3.8";
    char *argv[8];
    int k = 0;
    for (; pre[k] && k < 3; ++k) argv[k] = (char *)pre[k];
    argv[k++] = (char *)"-E"; /* the host's PYTHONPATH and PYTHONHOME are not this FMU's */
    argv[k++] = (char *)"-s";
    argv[k++] = (char *)"-c";
    argv[k++] = (char *)fcs_query_script;
    argv[k++] = (char *)need;
    argv[k++] = reqs;
    argv[k] = NULL;
    char *out = (char *)malloc(FCS_OUT_MAX);
    if (!out) {
        snprintf(why, whylen, "out of memory");
        return 0;
    }
    Config q = *c;
    q.library[0] = q.home[0] = q.path[0] = q.version[0] = '\0';
    q.missing[0] = '\1';
    int ran = run_capture(argv, out, FCS_OUT_MAX);
    for (char *line = out, *next; line && *line; line = next) {
        next = strchr(line, '\n');
        if (next) *next++ = '\0';
        parse_line(&q, line);
    }
    free(out);
    if (!ran || !q.version[0]) {
        snprintf(why, whylen, "not a working Python executable");
        return 0;
    }
    if (!version_ok(q.version, need)) {
        snprintf(why, whylen, "Python %s, older than the %s this FMU needs", q.version, need);
        return 0;
    }
    if (!q.library[0]) {
        snprintf(why, whylen, "Python %s without a shared libpython", q.version);
        return 0;
    }
    if (q.missing[0] == '\1') {
        snprintf(why, whylen, "Python %s did not answer which packages it has", q.version);
        return 0;
    }
    if (q.missing[0]) {
        snprintf(why, whylen, "Python %s lacks %s (resources/requirements.txt)", q.version, q.missing);
        return 0;
    }
    *c = q;
    return 1;
}

/* The interpreter recorded at build time, if everything it needs is still there. */
static int recorded_usable(const Config *c, char *why, size_t whylen) {
    if (!c->library[0]) {
        snprintf(why, whylen, "none recorded in resources/runtime.cfg");
        return 0;
    }
    if (!is_file(c->library)) {
        snprintf(why, whylen, "%s is not there", c->library);
        return 0;
    }
    if (c->home[0] && !is_dir(c->home)) {
        snprintf(why, whylen, "its home %s is not there", c->home);
        return 0;
    }
    const char *p = c->path;
    while (*p) {
        const char *e = strchr(p, FCS_PATHSEP);
        size_t n = e ? (size_t)(e - p) : strlen(p);
        char dir[FCS_MAX_PATH];
        snprintf(dir, sizeof dir, "%.*s", (int)(n < sizeof dir ? n : sizeof dir - 1), p);
        if (dir[0] && !is_dir(dir)) {
            snprintf(why, whylen, "its package folder %s is not there", dir);
            return 0;
        }
        p += n + (e ? 1 : 0);
    }
    return 1;
}

/* Append "; <what>: <why>" to the list of interpreters tried. */
static void tried(char *list, size_t cap, const char *what, const char *why) {
    size_t n = strlen(list);
    if (n + 8 < cap) snprintf(list + n, cap - n, "%s%s: %s", n ? "; " : "", what, why);
}

/* Find a Python to start in this process: $FUZZYCOSIM_PYTHON when set; else the recorded
 * one; else python3, python3.X and python on PATH (on Windows also the py launcher and the
 * PythonCore registry keys), the first that is recent enough and imports the FMU's
 * requirements. `note` says which one was taken when it is not the recorded one. */
/* Try one candidate interpreter (argv, named `label` in messages): 1 when usable, with the
 * note saying it is used; else its reason is added to `list`. */
static int try_candidate(const char *const argv[], const char *label, const char *resources, Config *c,
                         char *list, char *note, size_t notelen) {
    char why[FCS_MAX_PATH + 256];
    if (query_python(argv, resources, c, why, sizeof why)) {
        snprintf(note, notelen, "the build interpreter is not usable; using %s (Python %s)", label, c->version);
        return 1;
    }
    tried(list, 8192, label, why);
    return 0;
}

static int find_python(Config *c, const char *resources, char *err, size_t errlen, char *note, size_t notelen) {
    char why[FCS_MAX_PATH + 256];
    const char *override = getenv("FUZZYCOSIM_PYTHON");
    note[0] = '\0';
    if (override && *override) {
        const char *argv[] = {override, NULL};
        if (query_python(argv, resources, c, why, sizeof why)) return 1;
        snprintf(err, errlen, "FUZZYCOSIM_PYTHON=%s: %s", override, why);
        return 0;
    }
    if (recorded_usable(c, why, sizeof why)) return 1;
    char *list = (char *)calloc(1, 8192);
    if (!list) {
        snprintf(err, errlen, "out of memory");
        return 0;
    }
    tried(list, 8192, "the build interpreter", why);
    char seen[16][FCS_MAX_PATH];
    int n_seen = 0, found = 0;
    const char *path = getenv("PATH");
    if (!path || !*path) path = "/usr/local/bin:/usr/bin:/bin";
    int minor_min = 8;
    if (c->requires[0]) sscanf(c->requires, "3.%d", &minor_min);
    /* names: python3, python3.40 .. python3.<oldest usable>, python */
    for (int k = 0; !found && k <= 40 - minor_min + 2 && n_seen < 16; ++k) {
        char exe_name[32];
        if (k == 0) snprintf(exe_name, sizeof exe_name, "python3" FCS_EXE_SUFFIX);
        else if (k == 40 - minor_min + 2) snprintf(exe_name, sizeof exe_name, "python" FCS_EXE_SUFFIX);
        else snprintf(exe_name, sizeof exe_name, "python3.%d" FCS_EXE_SUFFIX, 41 - k);
        for (const char *p = path; !found && *p && n_seen < 16;) {
            const char *e = strchr(p, FCS_PATHSEP);
            size_t len = e ? (size_t)(e - p) : strlen(p);
            char exe[FCS_MAX_PATH], real[FCS_MAX_PATH];
            snprintf(exe, sizeof exe, "%.*s/%s", (int)(len < 4000 ? len : 4000), p, exe_name);
            p += len + (e ? 1 : 0);
            if (!len || !is_executable(exe)) continue;
            real_path(exe, real, sizeof real);
            int dup = 0;
            for (int i = 0; i < n_seen; ++i) dup |= !strcmp(seen[i], real);
            if (dup) continue;
            snprintf(seen[n_seen++], FCS_MAX_PATH, "%s", real);
            const char *argv[] = {exe, NULL};
            found = try_candidate(argv, exe, resources, c, list, note, notelen);
        }
    }
#ifdef _WIN32
    /* the py launcher: its newest Python 3 */
    if (!found) {
        char py_exe[MAX_PATH];
        if (SearchPathA(NULL, "py.exe", NULL, MAX_PATH, py_exe, NULL)) {
            const char *argv[] = {py_exe, "-3", NULL};
            found = try_candidate(argv, "py -3", resources, c, list, note, notelen);
        }
    }
    /* the registry: HKCU, then HKLM, Software\Python\PythonCore\3.X\InstallPath */
    HKEY roots[2] = {HKEY_CURRENT_USER, HKEY_LOCAL_MACHINE};
    /* advapi32 is looked up, not linked: the DLL imports KERNEL32 and msvcrt only */
    typedef LONG(WINAPI * RegGetValueFn)(HKEY, LPCSTR, LPCSTR, DWORD, LPDWORD, PVOID, LPDWORD);
    HMODULE advapi = LoadLibraryA("advapi32.dll");
    RegGetValueFn reg_get = NULL;
    if (advapi) {
        FARPROC f = GetProcAddress(advapi, "RegGetValueA");
        memcpy(&reg_get, &f, sizeof reg_get);
    }
    for (int r = 0; reg_get && !found && r < 2; ++r) {
        for (int minor = 40; !found && minor >= minor_min; --minor) {
            char key[96], dir[MAX_PATH], exe[MAX_PATH + 16];
            DWORD size = sizeof dir;
            snprintf(key, sizeof key, "Software\\Python\\PythonCore\\3.%d\\InstallPath", minor);
            if (reg_get(roots[r], key, NULL, RRF_RT_REG_SZ, NULL, dir, &size) != ERROR_SUCCESS) continue;
            snprintf(exe, sizeof exe, "%s\\python.exe", dir);
            if (!is_executable(exe)) continue;
            const char *argv[] = {exe, NULL};
            found = try_candidate(argv, exe, resources, c, list, note, notelen);
        }
    }
    if (advapi) FreeLibrary(advapi);
#endif
    if (!found)
        snprintf(err, errlen, "no usable Python found (%s); install Python %s or newer with the packages of "
                 "resources/requirements.txt, or set FUZZYCOSIM_PYTHON to such a Python executable", list,
                 c->requires[0] ? c->requires : "3.8");
    free(list);
    return found;
}

/* Start the interpreter of `c` in this process (its library loaded): home and module search
 * path set through the C API, the host's environment neither read nor changed. */
static int start_interpreter(void *lib, const Config *c, char *err, size_t errlen) {
    void (*set_home)(const wchar_t *) = NULL;
    wchar_t *(*decode)(const char *, size_t *) = NULL;
    *(void **)(&set_home) = lib_sym(lib, "Py_SetPythonHome");
    *(void **)(&decode) = lib_sym(lib, "Py_DecodeLocale");
    int *ignore_env = (int *)lib_sym(lib, "Py_IgnoreEnvironmentFlag");
    int *no_user_site = (int *)lib_sym(lib, "Py_NoUserSiteDirectory");
    if (!set_home || !decode) {
        snprintf(err, errlen, "the Python library %s lacks Py_SetPythonHome", c->library);
        return 0;
    }
    if (ignore_env) *ignore_env = 1; /* PYTHONHOME, PYTHONPATH, PYTHONSTARTUP of the host: not ours */
    if (no_user_site) *no_user_site = 1;
    static wchar_t *home = NULL; /* must outlive the interpreter */
    if (c->home[0]) {
        home = decode(c->home, NULL);
        if (home) set_home(home);
    }
    py.InitializeEx(0); /* no signal handlers: the host keeps its own */
    if (!py.IsInitialized()) {
        snprintf(err, errlen, "the Python interpreter of %s did not start", c->library);
        return 0;
    }
    /* the package folders first, in their order, each with its .pth files (site.addsitedir) */
    int ok = 1;
    PyObject *sys = py.ImportModule("sys"), *site = py.ImportModule("site");
    PyObject *spath = sys ? py.GetAttrString(sys, "path") : NULL;
    PyObject *insert = spath ? py.GetAttrString(spath, "insert") : NULL;
    PyObject *adddir = site ? py.GetAttrString(site, "addsitedir") : NULL;
    long pos = 0;
    for (const char *p = c->path; ok && insert && adddir && *p;) {
        const char *e = strchr(p, FCS_PATHSEP);
        size_t n = e ? (size_t)(e - p) : strlen(p);
        char *dir = (char *)malloc(n + 1);
        if (dir) {
            memcpy(dir, p, n);
            dir[n] = '\0';
            PyObject *s = n ? py.UnicodeFromString(dir) : NULL;
            PyObject *i = py.LongFromLong(pos++);
            PyObject *r1 = s && i ? py.CallFunctionObjArgs(insert, i, s, NULL) : NULL;
            PyObject *r2 = r1 ? py.CallFunctionObjArgs(adddir, s, NULL) : NULL;
            if (n && !r2) ok = 0;
            if (r1) py.DecRef(r1);
            if (r2) py.DecRef(r2);
            if (s) py.DecRef(s);
            if (i) py.DecRef(i);
            free(dir);
        }
        p += n + (e ? 1 : 0);
    }
    if (!(insert && adddir)) ok = 0;
    if (insert) py.DecRef(insert);
    if (adddir) py.DecRef(adddir);
    if (spath) py.DecRef(spath);
    if (site) py.DecRef(site);
    if (sys) py.DecRef(sys);
    py.ErrClear();
    py.EvalSaveThread(); /* release the GIL: every call takes it with PyGILState_Ensure */
    if (!ok) snprintf(err, errlen, "the module search path of %s could not be set", c->library);
    return ok;
}

/* Make the Python C API usable: the host's interpreter, or one started here. `note` (may be
 * empty) says which interpreter was found when it is not the recorded one. */
static int ensure_python(const Config *cfg, const char *resources, char *err, size_t errlen, char *note,
                         size_t notelen) {
    int ok = 0;
    note[0] = '\0';
    char lock_why[256] = "";
    lock(lock_why, sizeof lock_why);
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
        ok = 0;
        Config c = *cfg;
        if (!find_python(&c, resources, err, errlen, note, notelen)) goto done;
        void *lib = lib_open_global(c.library);
        if (!lib) {
            snprintf(err, errlen, "cannot load %s (%s); set FUZZYCOSIM_PYTHON to a Python 3 "
                     "executable that has the packages of resources/requirements.txt",
                     c.library, lib_error());
            goto done;
        }
        if (!resolve_api(lib, err, errlen)) goto done;
        if (!py.IsInitialized() && !start_interpreter(lib, &c, err, errlen)) goto done;
    }
    py_ready = 1;
    ok = 1;
    if (lock_why[0]) {
        size_t used = strlen(note);
        snprintf(note + used, notelen - used, "%s%s", used ? "; " : "", lock_why);
    }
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
    int state;        /* FCS_ST_*: where the instance is in FMI's calling sequence */
    int prev_state;   /* the state before FCS_ST_ERROR (restored by a set FMU state) */
} Instance;

/* ------------------------------------------------------------------ calling sequence
 * The states of FMI 2.0 and 3.0 co-simulation this FMU has (no event, configuration or
 * asynchronous step modes) and, per function, the states it may be called in (FMI 2.0
 * section 4.2.4, FMI 3.0 section 4.2). A call in any other state returns an error with a
 * log line and puts the instance in the error state; there only fmi2FreeInstance /
 * fmi3FreeInstance, fmi2Reset / fmi3Reset and restoring or freeing an FMU state are
 * allowed. A function that fails (error status) in a lifecycle or step call puts it
 * there too; a refused get or set of values leaves the state as it was. */
#define FCS_ST_INSTANTIATED 1
#define FCS_ST_INIT 2
#define FCS_ST_STEP 4        /* after initialization: stepComplete (FMI 2.0), Step Mode (3.0) */
#define FCS_ST_STEP_FAILED 8 /* FMI 2.0 stepFailed: a discarded step with fmi2Terminated true */
#define FCS_ST_TERMINATED 16
#define FCS_ST_ERROR 32
#define FCS_ST_ANY 63
#define FCS_M_SETUP FCS_ST_INSTANTIATED
#define FCS_M_GET (FCS_ST_INIT | FCS_ST_STEP | FCS_ST_STEP_FAILED | FCS_ST_TERMINATED)
#define FCS_M_SET (FCS_ST_INSTANTIATED | FCS_ST_INIT | FCS_ST_STEP)
#define FCS_M_STATE (FCS_ST_INSTANTIATED | FCS_ST_INIT | FCS_ST_STEP | FCS_ST_STEP_FAILED | FCS_ST_TERMINATED)
#define FCS_M_RESTORE (FCS_M_STATE | FCS_ST_ERROR)
#define FCS_M_TERMINATE (FCS_ST_STEP | FCS_ST_STEP_FAILED)
#define FCS_M_STATUS (FCS_ST_STEP | FCS_ST_STEP_FAILED)
#define FCS_M_LOGGING (FCS_ST_ANY & ~FCS_ST_ERROR)

static const char *state_name(int st) {
    switch (st) {
    case FCS_ST_INSTANTIATED: return "instantiated (initialization has not begun)";
    case FCS_ST_INIT: return "in initialization mode";
    case FCS_ST_STEP: return "stepping (initialization has ended)";
    case FCS_ST_STEP_FAILED: return "stopped: a step ended the simulation";
    case FCS_ST_TERMINATED: return "terminated";
    default: return "in the error state, where only freeing, resetting and restoring an FMU state are allowed";
    }
}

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
    int lifecycle;   /* FCS_ST_INSTANTIATED or FCS_ST_INIT when taken before stepping; else 0 */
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

static void enter_error(Instance *in) {
    if (in->state != FCS_ST_ERROR) {
        in->prev_state = in->state;
        in->state = FCS_ST_ERROR;
    }
}

/* May `fn` be called now? If not: the log line, the error state, and 0. */
static int allowed(Instance *in, const char *fn, int mask) {
    if (in->state & mask) return 1;
    emitf(in, FCS_ERROR, "logStatusError", "%s: not allowed while the instance is %s (%s calling sequence)", fn,
          state_name(in->state), strcmp(in->api, "fmi3") ? "FMI 2.0" : "FMI 3.0");
    enter_error(in);
    return 0;
}

/* The state after a lifecycle or step call that returned `s`: `next` (0: unchanged), or error. */
static fcs_Status moved(Instance *in, fcs_Status s, int next) {
    if (s >= FCS_ERROR) enter_error(in);
    else if (next) in->state = next;
    return s;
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

#define ENTER(fn, mask)                            \
    Instance *in = checked(c);                     \
    if (!in) return FCS_ERROR;                     \
    if (!allowed(in, fn, mask)) return FCS_ERROR;  \
    int gil_ = py.GILStateEnsure();                \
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

/* A slave holding resources outside the process's memory (the exported loop's temporary
 * folder) releases them through its optional release() method here: fmi2FreeInstance may
 * come without fmi2Terminate, and a C host never finalizes the interpreter, so neither the
 * slave's collection nor an exit handler is certain to run. Errors are ignored (GIL held). */
static void release_slave(Instance *in) {
    if (!in->slave) return;
    PyObject *fn = py.GetAttrString(in->slave, "release");
    if (!fn) {
        py.ErrClear();
        return;
    }
    PyObject *r = py.CallFunctionObjArgs(fn, NULL);
    if (r) py.DecRef(r);
    else py.ErrClear();
    py.DecRef(fn);
}

static void drop_slave(Instance *in) {
    release_slave(in);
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
    if (!instanceName || !*instanceName) FAIL("no instance name given (it must be a non-empty string)");
    if (!token)
        FAIL("no %s given", strcmp(api, "fmi3") ? "GUID" : "instantiation token");
    if (resourceLocation && *resourceLocation) {
        if (!uri_to_path(resourceLocation, in->resources, sizeof in->resources))
            FAIL("invalid resource location %s", resourceLocation);
    } else if (!own_resources(in->resources, sizeof in->resources)) {
        FAIL("no resource location given and the FMU's own folder cannot be found");
    }
    if (!read_config(in->resources, &in->cfg, err, sizeof err)) FAIL("%s", err);
    if (in->cfg.guid[0] && strcmp(token, in->cfg.guid) != 0)
        FAIL("%s %s does not match this FMU's %s", strcmp(api, "fmi3") ? "GUID" : "instantiation token", token,
             in->cfg.guid);
    char note[FCS_MAX_PATH + 128];
    if (!ensure_python(&in->cfg, in->resources, err, sizeof err, note, sizeof note)) FAIL("%s", err);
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
        in->magic = FCS_MAGIC;
        if (note[0]) emitf(in, FCS_WARNING, "logStatusWarning", "%s: %s", fn, note);
        py.GILStateRelease(gil);
    }
    in->set_digest = FCS_FNV_OFFSET;
    in->state = FCS_ST_INSTANTIATED;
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
    char fn[32];
    snprintf(fn, sizeof fn, "%sSetDebugLogging", in->api);
    if (!allowed(in, fn, FCS_M_LOGGING)) return FCS_ERROR;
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
    ENTER(fn, FCS_M_SETUP);
    PyObject *t0 = py.FloatFromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? py.FloatFromDouble(stopTime) : (py.IncRef(py.None), py.None);
    PyObject *tol = toleranceDefined ? py.FloatFromDouble(tolerance) : (py.IncRef(py.None), py.None);
    in->last_time = startTime;
    fcs_Status s = call_method(in, fn_, "setup_experiment", t0, t1, tol);
    py.DecRef(t0);
    py.DecRef(t1);
    py.DecRef(tol);
    LEAVE(moved(in, s, 0));
}

/* A lifecycle call without arguments (enter/exit initialization, terminate), allowed in
 * the states `mask`; the instance is in state `next` after it. */
static fcs_Status core_call(void *c, const char *fn, const char *method, int mask, int next) {
    ENTER(fn, mask);
    LEAVE(moved(in, call_method(in, fn_, method, NULL, NULL, NULL), next));
}

static fcs_Status core_reset(void *c, const char *fn) {
    ENTER(fn, FCS_ST_ANY);
    forget_refusal(in);
    drop_slave(in);
    if (!make_slave(in)) {
        fcs_Status s = report_exception(in, fn_);
        drop_slave(in);
        LEAVE(moved(in, s == FCS_OK ? FCS_ERROR : s, 0));
    }
    flush_log(in);
    update_stepping(in);
    LEAVE(moved(in, FCS_OK, FCS_ST_INSTANTIATED));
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
    ENTER(fn, FCS_M_GET);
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
        case T_INTEGER: {
            long v = py.LongAsLong(item);
            if (!(v == -1 && py.ErrOccurred()) && (v < INT_MIN || v > INT_MAX)) {
                emitf(in, FCS_ERROR, "logStatusError", "%s: value reference %u holds %ld, outside the 32-bit "
                      "Integer range", fn_, (unsigned)vr[i], v);
                st = FCS_ERROR;
            }
            ((int *)value)[i] = (int)v;
            break;
        }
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
    ENTER(fn, FCS_M_SET);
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
    ENTER(fn, FCS_M_STATE);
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
    /* a state taken before initialization ended brings the instance back there (the model's
     * own state is that of an instance not yet initialized) */
    st->lifecycle = in->state & (FCS_ST_INSTANTIATED | FCS_ST_INIT);
    *FMUstate = st;
    flush_log(in);
    LEAVE(FCS_OK);
}

static fcs_Status core_set_state(void *c, const char *fn, void *FMUstate) {
    ENTER(fn, FCS_M_RESTORE);
    State *st = checked_state(in, fn_, FMUstate);
    if (!st) LEAVE(FCS_ERROR);
    forget_refusal(in);
    fcs_Status s = call_method(in, fn_, "_set_fmu_state", st->state, NULL, NULL);
    if (s < FCS_ERROR) { /* back where the instance was before a failed step or an error */
        int back = in->state == FCS_ST_ERROR ? in->prev_state : in->state;
        in->state = back == FCS_ST_STEP_FAILED || back == FCS_ST_ERROR || !back ? FCS_ST_STEP : back;
        if (st->lifecycle) in->state = st->lifecycle;
    }
    LEAVE(s);
}

static fcs_Status core_free_state(void *c, const char *fn, void **FMUstate) {
    ENTER(fn, FCS_M_RESTORE);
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
    ENTER(fn, FCS_M_STATE);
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
    ENTER(fn, FCS_M_STATE);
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
    ENTER(fn, FCS_M_RESTORE);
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
    ENTER(fn, FCS_ST_STEP);
    PyObject *pt = py.FloatFromDouble(t);
    PyObject *ph = py.FloatFromDouble(h);
    PyObject *r = (pt && ph) ? py.CallFunctionObjArgs(in->m_do_step, pt, ph, NULL) : NULL;
    if (pt) py.DecRef(pt);
    if (ph) py.DecRef(ph);
    if (!r) LEAVE(moved(in, report_exception(in, fn_), 0));
    int ok = py.ObjectIsTrue(r);
    py.DecRef(r);
    if (ok < 0) LEAVE(moved(in, report_exception(in, fn_), 0));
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
        if (in->cannot_go_on && strcmp(in->api, "fmi3")) in->state = FCS_ST_STEP_FAILED;
        LEAVE(FCS_DISCARD);
    }
    in->refused = 0;
    in->last_time = t + h;
    LEAVE(FCS_OK);
}

/* slave.stop_requested: has a step asked the master to end the simulation? */
static fcs_Status core_stop_requested(void *c, const char *fn, int *value) {
    ENTER(fn, FCS_ST_ANY);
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
