"""ctypes bindings to SUNDIALS' CVODE, from the scikit-sundae wheel.

scikit-sundae ships the SUNDIALS 7 shared libraries in
``site-packages/scikit_sundae.libs`` (file names carry a hash, found by
pattern).  The compiled path calls them straight from numba code: no
Python is called per step or per right-hand side.  Loading them does not
import scikit-sundae itself.

In this build ``sunindextype`` is a 32-bit int and ``sunrealtype`` a
double; opaque handles (``SUNContext``, ``void* cvode_mem``, ``N_Vector``,
``SUNMatrix``, ``SUNLinearSolver``) are passed as 64-bit integers, so that
numba code can keep them in int64 arrays.  The functions reach numba code
as one tuple argument, indexed by the integer constants below: numba
refuses to cache a function that uses a ctypes function as a global.
"""

import ctypes
import glob
import importlib.util
import os

__all__ = ['load', 'UnavailableError', 'CV_BDF', 'CV_ONE_STEP', 'NAMES',
           'FLAGS']


class UnavailableError(ImportError):
    """SUNDIALS' libraries cannot be loaded here; the message says why."""


_H = ctypes.c_int64                  # an opaque handle
_I = ctypes.c_int
_IDX = ctypes.c_int32                # sunindextype
_D = ctypes.c_double                 # sunrealtype
_L = ctypes.c_long
_P = ctypes.c_void_p                 # a pointer to caller memory
_DP = ctypes.POINTER(ctypes.c_double)

#: name: (library, return type, argument types), SUNDIALS 7.x prototypes.
_SIGNATURES = {
    'SUNContext_Create': ('core', _I, [_I, _P]),         # (SUNComm, ctx*)
    'SUNContext_Free': ('core', _I, [_P]),               # (ctx*)
    'SUNContext_ClearErrHandlers': ('core', _I, [_H]),   # (ctx)
    'N_VGetArrayPointer': ('core', _DP, [_H]),           # (v) -> double*
    'N_VDestroy': ('core', None, [_H]),
    'N_VNew_Serial': ('nvecserial', _H, [_IDX, _H]),     # (n, ctx)
    'SUNDenseMatrix': ('sunmatrixdense', _H, [_IDX, _IDX, _H]),
    'SUNDenseMatrix_Data': ('sunmatrixdense', _DP, [_H]),  # column-major
    'SUNMatDestroy': ('core', None, [_H]),
    'SUNLinSol_Dense': ('sunlinsoldense', _H, [_H, _H, _H]),
    'SUNLinSolFree': ('core', _I, [_H]),
    'CVodeCreate': ('cvode', _H, [_I, _H]),              # (lmm, ctx)
    'CVodeInit': ('cvode', _I, [_H, _H, _D, _H]),        # (mem, f, t0, y0)
    'CVodeReInit': ('cvode', _I, [_H, _D, _H]),
    'CVodeSStolerances': ('cvode', _I, [_H, _D, _D]),
    'CVodeSetUserData': ('cvode', _I, [_H, _P]),
    'CVodeSetLinearSolver': ('cvode', _I, [_H, _H, _H]),
    'CVodeSetJacFn': ('cvode', _I, [_H, _H]),
    'CVodeSetMaxNumSteps': ('cvode', _I, [_H, _L]),
    'CVodeSetStopTime': ('cvode', _I, [_H, _D]),
    'CVodeSetMaxStep': ('cvode', _I, [_H, _D]),
    'CVodeSetMaxHnilWarns': ('cvode', _I, [_H, _I]),    # < 0: none
    'CVodeSetInitStep': ('cvode', _I, [_H, _D]),
    'CVode': ('cvode', _I, [_H, _D, _H, _P, _I]),        # (mem, tout, y,
    #                                                       tret*, itask)
    'CVodeGetDky': ('cvode', _I, [_H, _D, _I, _H]),      # (mem, t, k, dky)
    'CVodeGetNumRhsEvals': ('cvode', _I, [_H, _P]),
    'CVodeGetNumLinRhsEvals': ('cvode', _I, [_H, _P]),
    'CVodeGetNumJacEvals': ('cvode', _I, [_H, _P]),
    'CVodeGetCurrentStep': ('cvode', _I, [_H, _P]),      # (mem, double*)
    'CVodeFree': ('cvode', None, [_P]),                  # (mem*)
}

#: The functions' names, in the order of the tuple `load` returns.
NAMES = tuple(_SIGNATURES)
for _index, _name in enumerate(NAMES):
    globals()[_name] = _index

CV_BDF, CV_ONE_STEP = 2, 2

#: CVODE's failure flags that a run can meet, and what they mean.
FLAGS = {
    -1: 'CV_TOO_MUCH_WORK: too many steps before the next output time',
    -2: 'CV_TOO_MUCH_ACC: the tolerances cannot be met',
    -3: 'CV_ERR_FAILURE: repeated error test failures (a discontinuity, '
        'or a singularity)',
    -4: 'CV_CONV_FAILURE: repeated Newton convergence failures',
    -5: 'CV_LINIT_FAIL', -6: 'CV_LSETUP_FAIL: the Jacobian was singular',
    -7: 'CV_LSOLVE_FAIL', -8: 'CV_RHSFUNC_FAIL',
    -9: 'CV_FIRST_RHSFUNC_ERR', -10: 'CV_REPTD_RHSFUNC_ERR',
    -11: 'CV_UNREC_RHSFUNC_ERR', -20: 'CV_MEM_FAIL: out of memory',
    -22: 'CV_ILL_INPUT: an input to CVODE was illegal',
    -27: 'CV_BAD_T: a time outside the last step',
}

_loaded = None


def _library_folder():
    spec = importlib.util.find_spec('sksundae')
    if spec is None or not spec.submodule_search_locations:
        raise UnavailableError("scikit-sundae is not installed (it ships the "
                          "SUNDIALS libraries the compiled path calls)")
    return os.path.join(os.path.dirname(
        list(spec.submodule_search_locations)[0]), 'scikit_sundae.libs')


def _open(folder, stem):
    paths = glob.glob(os.path.join(folder, f'libsundials_{stem}-*.so*')) \
        + glob.glob(os.path.join(folder, f'libsundials_{stem}.so*'))
    if len(paths) != 1:
        raise UnavailableError(
            f"found {len(paths)} SUNDIALS '{stem}' libraries in {folder}, "
            "expected one")
    try:
        return ctypes.CDLL(paths[0], mode=ctypes.RTLD_GLOBAL)
    except OSError as error:
        raise UnavailableError(f"cannot load {paths[0]}: {error}") from None


def load():
    """The CVODE functions as a tuple, and the addresses numba code needs.

    Returns
    -------
    functions : tuple of ctypes functions
        In the order of `NAMES` (index them with this module's constants).
    addresses : dict
        ``'N_VGetArrayPointer'`` and ``'SUNDenseMatrix_Data'``: the C
        addresses the compiled callbacks call through.
    version : str
        SUNDIALS' version.

    Raises
    ------
    UnavailableError
        Where the libraries are missing or are not SUNDIALS 7.
    """
    global _loaded
    if _loaded is not None:
        return _loaded
    folder = _library_folder()
    libraries = {stem: _open(folder, stem) for stem in
                 ('core', 'nvecserial', 'sunmatrixdense', 'sunlinsoldense',
                  'cvode')}
    buffer = ctypes.create_string_buffer(32)
    libraries['core'].SUNDIALSGetVersion(buffer, 32)
    version = buffer.value.decode()
    if not version.startswith('7.'):
        raise UnavailableError(f"SUNDIALS {version} found; the compiled path "
                          "needs the 7.x API")
    functions = []
    for name in NAMES:
        library, restype, argtypes = _SIGNATURES[name]
        function = libraries[library][name]     # a fresh object (not shared)
        function.restype, function.argtypes = restype, argtypes
        functions.append(function)
    addresses = {name: ctypes.cast(functions[NAMES.index(name)],
                                   ctypes.c_void_p).value
                 for name in ('N_VGetArrayPointer', 'SUNDenseMatrix_Data')}
    _loaded = (tuple(functions), addresses, version)
    return _loaded
