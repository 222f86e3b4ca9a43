/* Single-pose kernel calls from Python without numba's argument handling.

   A call through a numba entry point unboxes every array argument (a memory-info record
   allocated and freed per array) after the caller has allocated the output with np.empty:
   for one FK that is most of its time. This module only adapts arguments: it takes one
   float64 array of the shape the kernel reads (any strides, copied into a local buffer) and
   optionally another parameter vector K (another TOOL / BASE), allocates the fresh output
   array, and calls the kernel, a numba cfunc (C ABI, compiled
   from the same Python source as the other kernels: _arm_pose_cfuncs.py). No kinematics
   here. Any other input returns None and the caller takes its general path.

   Built on first use where a C compiler and Python's headers exist (_pose_calls.py);
   without them the numba entry points serve the same calls. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <stdint.h>
#include <string.h>

/* The kernel: (kind, input, parameter vector K, output) -> FL1 (FK) or 0 (IK); the kinds
   are _arm_pose_cfuncs' FK, IK_MATRIX, IK_VECTOR. */
typedef int64_t (*pose_kernel)(int64_t kind, const double *input, const double *K, double *output);

typedef struct {
    pose_kernel kernel;
    int64_t vector_kind;        /* the kind for a (6,) input, or -1: not taken */
    int64_t matrix_kind;        /* the kind for a (4, 4) input, or -1 */
    PyObject *K;                /* the parameter vector, kept alive while the call exists */
    const double *K_data;
    npy_intp K_length;          /* what the kernel reads of K (and of a K given with a call) */
    npy_intp out_dims[2];
    int return_flag;            /* FK: return (output, FL1); IK: the output alone */
} bound_call;

static const char CAPSULE_NAME[] = "armhand.kinematics.pose_call";

/* Copy the float64 elements of `x` into `into` when `x` is exactly an ndarray of native
   float64 with `ndim` dimensions of `dims`; 0 (nothing copied) otherwise. */
static int copy_input(PyObject *x, int ndim, const npy_intp *dims, double *into) {
    if (!PyArray_CheckExact(x)) return 0;
    PyArrayObject *a = (PyArrayObject *)x;
    if (PyArray_NDIM(a) != ndim || PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(a)) return 0;
    const npy_intp *shape = PyArray_DIMS(a), *strides = PyArray_STRIDES(a);
    for (int d = 0; d < ndim; d++)
        if (shape[d] != dims[d]) return 0;
    const char *data = PyArray_BYTES(a);
    if (ndim == 1) {
        for (npy_intp i = 0; i < dims[0]; i++) memcpy(into + i, data + i * strides[0], sizeof(double));
    } else {
        for (npy_intp i = 0; i < dims[0]; i++)
            for (npy_intp j = 0; j < dims[1]; j++)
                memcpy(into + i * dims[1] + j, data + i * strides[0] + j * strides[1], sizeof(double));
    }
    return 1;
}

/* Whether K is a parameter vector the kernel may read through a raw pointer. */
static int usable_K(PyObject *K, npy_intp length) {
    if (!PyArray_Check(K)) return 0;
    PyArrayObject *k = (PyArrayObject *)K;
    return PyArray_TYPE(k) == NPY_DOUBLE && PyArray_NDIM(k) == 1 && PyArray_DIM(k, 0) == length &&
           PyArray_IS_C_CONTIGUOUS(k) && PyArray_ISNOTSWAPPED(k) && PyArray_ISALIGNED(k);
}

static const npy_intp VECTOR6[1] = {6};
static const npy_intp MATRIX4[2] = {4, 4};

static PyObject *call(PyObject *capsule, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 1 && nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "a pose call takes the input, and optionally another K");
        return NULL;
    }
    bound_call *bound = (bound_call *)PyCapsule_GetPointer(capsule, CAPSULE_NAME);
    if (bound == NULL) return NULL;
    const double *K_data = bound->K_data;
    if (nargs == 2) { /* another TOOL / BASE: its own K, of the same layout */
        if (!usable_K(args[1], bound->K_length)) {
            PyErr_SetString(PyExc_ValueError, "K must be an aligned, C-contiguous float64 vector of the bound length");
            return NULL;
        }
        K_data = (const double *)PyArray_DATA((PyArrayObject *)args[1]);
    }
    double input[16];
    int64_t kind = -1;
    if (bound->vector_kind >= 0 && copy_input(args[0], 1, VECTOR6, input))
        kind = bound->vector_kind;
    else if (bound->matrix_kind >= 0 && copy_input(args[0], 2, MATRIX4, input))
        kind = bound->matrix_kind;
    if (kind < 0) Py_RETURN_NONE;
    PyObject *output = PyArray_SimpleNew(2, bound->out_dims, NPY_DOUBLE);
    if (output == NULL) return NULL;
    int64_t flag = bound->kernel(kind, input, K_data, (double *)PyArray_DATA((PyArrayObject *)output));
    if (!bound->return_flag) return output;
    PyObject *flag_object = PyLong_FromLongLong(flag);
    if (flag_object == NULL) {
        Py_DECREF(output);
        return NULL;
    }
    PyObject *result = PyTuple_New(2);
    if (result == NULL) {
        Py_DECREF(output);
        Py_DECREF(flag_object);
        return NULL;
    }
    PyTuple_SET_ITEM(result, 0, output);
    PyTuple_SET_ITEM(result, 1, flag_object);
    return result;
}

static void release(PyObject *capsule) {
    bound_call *bound = (bound_call *)PyCapsule_GetPointer(capsule, CAPSULE_NAME);
    if (bound != NULL) {
        Py_XDECREF(bound->K);
        PyMem_Free(bound);
    }
}

static PyMethodDef call_def = {"pose_call", (PyCFunction)(void (*)(void))call, METH_FASTCALL,
                               "One pose through a compiled kernel; None when the input is not the "
                               "float64 array of the kernel's shape."};

/* bind(kernel, vector_kind, matrix_kind, K, out_rows, out_cols, return_flag) -> a callable
   call(x) or call(x, K_other) of one array (and another K of the same length). kernel is the
   cfunc's address; a kind of -1: that input is not taken. K must be a C-contiguous float64
   vector of the length the kernel reads, and out_rows x out_cols what
   it writes (4 x 4 for FK, 8 x 6 for IK): the caller (_pose_calls.py) knows those sizes, the
   call reads and writes through raw pointers. */
static PyObject *bind(PyObject *module, PyObject *args) {
    PyObject *address, *K;
    long long vector_kind, matrix_kind;
    int return_flag;
    Py_ssize_t rows, cols;
    if (!PyArg_ParseTuple(args, "OLLO!nnp", &address, &vector_kind, &matrix_kind, &PyArray_Type, &K, &rows,
                          &cols, &return_flag))
        return NULL;
    if (!usable_K(K, PyArray_SIZE((PyArrayObject *)K)) || PyArray_SIZE((PyArrayObject *)K) < 1) {
        PyErr_SetString(PyExc_ValueError, "K must be an aligned, C-contiguous float64 vector");
        return NULL;
    }
    if (rows < 1 || cols < 1) {
        PyErr_SetString(PyExc_ValueError, "the output needs at least one row and column");
        return NULL;
    }
    if (vector_kind < 0 && matrix_kind < 0) {
        PyErr_SetString(PyExc_ValueError, "no input kind is taken");
        return NULL;
    }
    pose_kernel kernel = (pose_kernel)PyLong_AsVoidPtr(address);
    if (kernel == NULL) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "no kernel address");
        return NULL;
    }
    bound_call *bound = (bound_call *)PyMem_Malloc(sizeof(bound_call));
    if (bound == NULL) return PyErr_NoMemory();
    bound->kernel = kernel;
    bound->vector_kind = vector_kind;
    bound->matrix_kind = matrix_kind;
    Py_INCREF(K);
    bound->K = K;
    bound->K_data = (const double *)PyArray_DATA((PyArrayObject *)K);
    bound->K_length = PyArray_SIZE((PyArrayObject *)K);
    bound->out_dims[0] = rows;
    bound->out_dims[1] = cols;
    bound->return_flag = return_flag;
    PyObject *capsule = PyCapsule_New(bound, CAPSULE_NAME, release);
    if (capsule == NULL) {
        Py_DECREF(K);
        PyMem_Free(bound);
        return NULL;
    }
    PyObject *function = PyCFunction_New(&call_def, capsule);
    Py_DECREF(capsule);
    return function;
}

static PyMethodDef methods[] = {
    {"bind", bind, METH_VARARGS, "bind(kernel, vector_kind, matrix_kind, K, out_rows, out_cols, return_flag)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {PyModuleDef_HEAD_INIT, "_pose_calls_c", NULL, -1, methods};

PyMODINIT_FUNC PyInit__pose_calls_c(void) {
    import_array();
    return PyModule_Create(&module_def);
}
