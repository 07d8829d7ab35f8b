/*
 * The part of the CPython C API the FMU runtime uses, resolved at run time.
 *
 * The runtime has no link-time dependency on libpython: every function is looked up
 * with dlsym/GetProcAddress, in the running process when the host is Python, or in
 * the libpython the runtime loads itself. Only functions of CPython's stable ABI (and
 * two data symbols, Py_None and PyExc_KeyboardInterrupt) are used, so one binary works
 * with any CPython 3.8 or newer. No macro of Python.h is used: reference counts go
 * through Py_IncRef/Py_DecRef.
 */
#ifndef FUZZYCOSIM_PYAPI_H
#define FUZZYCOSIM_PYAPI_H

#include <stddef.h>

#ifdef _WIN32
#include <basetsd.h>
typedef SSIZE_T fcs_ssize_t;
#else
#include <sys/types.h>
typedef ssize_t fcs_ssize_t;
#endif

typedef struct fcs_PyObject PyObject; /* opaque */

/* Py_buffer of the stable ABI (3.11+; the same layout since Python 3.3) */
typedef struct {
    void *buf;
    PyObject *obj;
    fcs_ssize_t len;
    fcs_ssize_t itemsize;
    int readonly;
    int ndim;
    char *format;
    fcs_ssize_t *shape;
    fcs_ssize_t *strides;
    fcs_ssize_t *suboffsets;
    void *internal;
} fcs_Py_buffer;

#define FCS_PyBUF_WRITABLE 0x0001
#define FCS_PyBUF_FORMAT 0x0004

/* Py_file_input of Include/compile.h (stable since Python 2) */
#define FCS_PY_FILE_INPUT 257

typedef struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*EvalSaveThread)(void);
    int (*GILStateEnsure)(void);
    void (*GILStateRelease)(int);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*CompileString)(const char *, const char *, int);
    PyObject *(*ExecCodeModule)(const char *, PyObject *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    PyObject *(*Call)(PyObject *, PyObject *, PyObject *);
    PyObject *(*CallFunctionObjArgs)(PyObject *, ...);
    PyObject *(*TupleNew)(fcs_ssize_t);
    int (*TupleSetItem)(PyObject *, fcs_ssize_t, PyObject *);
    PyObject *(*DictNew)(void);
    int (*DictSetItemString)(PyObject *, const char *, PyObject *);
    PyObject *(*UnicodeFromString)(const char *);
    const char *(*UnicodeAsUTF8AndSize)(PyObject *, fcs_ssize_t *);
    PyObject *(*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject *);
    PyObject *(*LongFromLong)(long);
    PyObject *(*LongFromUnsignedLong)(unsigned long);
    long (*LongAsLong)(PyObject *);
    PyObject *(*BoolFromLong)(long);
    int (*ObjectIsTrue)(PyObject *);
    PyObject *(*ListNew)(fcs_ssize_t);
    int (*ListSetItem)(PyObject *, fcs_ssize_t, PyObject *);
    fcs_ssize_t (*SequenceSize)(PyObject *);
    PyObject *(*SequenceGetItem)(PyObject *, fcs_ssize_t);
    PyObject *(*BytesFromStringAndSize)(const char *, fcs_ssize_t);
    int (*BytesAsStringAndSize)(PyObject *, char **, fcs_ssize_t *);
    PyObject *(*ErrOccurred)(void);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    void (*ErrNormalizeException)(PyObject **, PyObject **, PyObject **);
    void (*ErrClear)(void);
    int (*ErrGivenExceptionMatches)(PyObject *, PyObject *);
    void (*ErrSetInterrupt)(void);
    PyObject *(*GetAttr)(PyObject *, PyObject *);
    int (*SetAttr)(PyObject *, PyObject *, PyObject *);
    /* optional (NULL before Python 3.11): direct access to numpy arrays' data */
    int (*GetBuffer)(PyObject *, fcs_Py_buffer *, int);
    void (*BufferRelease)(fcs_Py_buffer *);
    PyObject **ExcKeyboardInterrupt; /* address of the PyObject* data symbol */
    PyObject *None;                  /* address of _Py_NoneStruct */
} fcs_PyApi;

#endif
