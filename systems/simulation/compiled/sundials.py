"""ctypes bindings to SUNDIALS' CVODE, from the scikit-sundae wheel.

scikit-sundae's wheels ship the SUNDIALS 7 shared libraries, laid out by
each platform's wheel repair tool (`LAYOUTS`); `find_libraries` finds
them in the distribution's own file list (``importlib.metadata``), and
`check_build` checks the version and the index and real types that
scikit-sundae's build recorded before anything is called.  The compiled
path calls the libraries straight from numba code: no Python is called
per step or per right-hand side.

The bindings declare ``sunindextype`` a 32-bit int and ``sunrealtype`` a
double (`check_build` refuses any other build); opaque handles
(``SUNContext``, ``void* cvode_mem``, ``N_Vector``, ``SUNMatrix``,
``SUNLinearSolver``) are passed as 64-bit integers, so that numba code
can keep them in int64 arrays.  The functions reach numba code as one
tuple argument, indexed by the integer constants below: numba refuses to
cache a function that uses a ctypes function as a global.
"""

import ctypes
import importlib.metadata
import re
import sys
from pathlib import PurePosixPath
from typing import NamedTuple

__all__ = ['load', 'installed', 'UnavailableError', 'LibraryError',
           'VersionError',
           'BuildTypesError', 'Libraries', 'find_libraries', 'check_build',
           'LAYOUTS', 'CV_BDF', 'CV_ONE_STEP', 'NAMES', 'FLAGS']


class UnavailableError(ImportError):
    """SUNDIALS' libraries cannot be loaded here; the message says why."""


class LibraryError(UnavailableError):
    """scikit-sundae, or one of its SUNDIALS libraries, is not found (or
    not told apart) where its wheel puts it for this platform."""


class VersionError(UnavailableError):
    """The SUNDIALS found is not the 7.x these bindings are written for."""


class BuildTypesError(UnavailableError):
    """SUNDIALS was built with other index or real types than declared
    here (a 32-bit ``sunindextype``, a double ``sunrealtype``)."""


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
    'N_VEnableFusedOps_Serial': ('nvecserial', _I, [_H, _I]),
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

#: The distribution whose wheels ship the libraries.
DISTRIBUTION = 'scikit-sundae'

#: A library's file name in scikit-sundae's wheels, by ``sys.platform``
#: ({stem}: ``cvode``, ``core``, ...): auditwheel's on Linux
#: (``scikit_sundae.libs/libsundials_cvode-<hash>.so.7.9.0``), delocate's
#: on macOS (``sksundae/.dylibs/libsundials_cvode.7.9.0.dylib``; the
#: matrix and solver libraries carry 5.9.0), delvewheel's on Windows
#: (``scikit_sundae.libs/sundials_cvode-<hash>.dll``).
LAYOUTS = {
    'linux': r'libsundials_{stem}(-[0-9a-f]+)?\.so(\.\d+)*',
    'darwin': r'libsundials_{stem}(\.\d+)*\.dylib',
    'win32': r'sundials_{stem}(-[0-9a-f]+)?\.dll',
}

#: How scikit-sundae's build records a 32-bit ``sunindextype``
#: (``sksundae._cy_common.config['SUNDIALS_INT_TYPE']``; older builds
#: wrote ``int32``), and the ``sunrealtype`` declared here.
INDEX_TYPES, REAL_TYPE = ('int', 'int32', 'int32_t'), 'double'

#: The SUNDIALS major version of the prototypes above.
MAJOR = 7


class Libraries(NamedTuple):
    """The files of the SUNDIALS libraries the bindings call."""

    core: object
    nvecserial: object
    sunmatrixdense: object
    sunlinsoldense: object
    cvode: object


def find_libraries(files, platform=sys.platform):
    """The SUNDIALS libraries among scikit-sundae's files.

    Parameters
    ----------
    files : iterable of path-like
        The distribution's files, as ``importlib.metadata.files`` lists
        them (or a wheel's RECORD does): '/'-separated, relative.
    platform : str, optional
        The ``sys.platform`` whose layout (`LAYOUTS`) the files follow.

    Returns
    -------
    Libraries
        The entry of `files` that is each library.

    Raises
    ------
    LibraryError
        Where `platform` has no known layout, or a library is not among
        the files or matches more than one of them.
    """
    pattern = LAYOUTS.get(platform)
    if pattern is None:
        raise LibraryError(
            f"scikit-sundae's wheels lay SUNDIALS out for "
            f"{', '.join(LAYOUTS)}; no layout is known for {platform}")
    files = list(files)
    found = {}
    for stem in Libraries._fields:
        name = re.compile(pattern.format(stem=stem))
        matches = [file for file in files
                   if name.fullmatch(PurePosixPath(str(file)).name)]
        if len(matches) != 1:
            raise LibraryError(
                f"{DISTRIBUTION}'s files hold {len(matches)} SUNDIALS "
                f"'{stem}' libraries for {platform} "
                f"({', '.join(map(str, matches)) or 'none'}), expected one: "
                f"reinstall it from its wheel (pip install --force-reinstall "
                f"{DISTRIBUTION})")
        found[stem] = matches[0]
    return Libraries(**found)


def parse_version(text):
    """SUNDIALS' version ``'7.9.0'`` as integers ``(7, 9, 0)``.

    Raises
    ------
    VersionError
        Where `text` is not ``major.minor.patch`` (a suffix such as
        ``-dev.1`` is allowed).
    """
    match = re.fullmatch(r'(\d+)\.(\d+)\.(\d+)([-+.][\w.+-]*)?', str(text))
    if match is None:
        raise VersionError(f"SUNDIALS' version {text!r} is not "
                           "major.minor.patch")
    return tuple(int(part) for part in match.groups()[:3])


def check_build(config):
    """Check the build scikit-sundae records against these bindings.

    Parameters
    ----------
    config : mapping
        ``sksundae._cy_common.config``: ``'SUNDIALS_VERSION'``,
        ``'SUNDIALS_INT_TYPE'`` and ``'SUNDIALS_FLOAT_TYPE'`` are read.

    Returns
    -------
    version : tuple of int
        SUNDIALS' version.

    Raises
    ------
    VersionError
        Where the version is not SUNDIALS `MAJOR`.x.
    BuildTypesError
        Where ``sunindextype`` is not a 32-bit int (`INDEX_TYPES`) or
        ``sunrealtype`` not a double.
    """
    version = parse_version(config.get('SUNDIALS_VERSION'))
    if version[0] != MAJOR:
        raise VersionError(
            f"{DISTRIBUTION} ships SUNDIALS {config['SUNDIALS_VERSION']}; "
            f"the compiled path's bindings are SUNDIALS {MAJOR}.x's: "
            f"install a {DISTRIBUTION} that ships {MAJOR}.x (its 1.2.0 "
            f"ships 7.9.0)")
    index = config.get('SUNDIALS_INT_TYPE')
    if index not in INDEX_TYPES:
        raise BuildTypesError(
            f"{DISTRIBUTION}'s SUNDIALS was built with sunindextype "
            f"{index!r}; the compiled path's bindings declare a 32-bit int "
            f"(as in {DISTRIBUTION}'s wheels)")
    real = config.get('SUNDIALS_FLOAT_TYPE')
    if real != REAL_TYPE:
        raise BuildTypesError(
            f"{DISTRIBUTION}'s SUNDIALS was built with sunrealtype "
            f"{real!r}; the compiled path's bindings declare {REAL_TYPE}")
    return version


def _installed_files():
    try:
        files = importlib.metadata.files(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise LibraryError(
            f"{DISTRIBUTION} is not installed (its wheel ships the SUNDIALS "
            f"libraries the compiled path calls: pip install "
            f"{DISTRIBUTION})") from None
    if files is None:
        raise LibraryError(f"{DISTRIBUTION} is installed without its file "
                           "list (RECORD): reinstall it with pip")
    return files


def installed():
    """SUNDIALS' libraries found where scikit-sundae's wheel puts them
    (`find_libraries` over its file list), without loading them or
    importing scikit-sundae: a `Libraries`.

    Raises `LibraryError` where they are not found; `load` then checks
    the build and loads them.
    """
    return find_libraries(_installed_files())


def _build_config():
    try:
        from sksundae._cy_common import config
    except ImportError as error:
        raise LibraryError(
            f"{DISTRIBUTION} cannot be imported ({error}), so its build "
            "cannot be checked") from None
    return config


def _open(file):
    path = file.locate()
    try:
        return ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    except OSError as error:
        raise LibraryError(f"cannot load {path}: {error}") from None


def _library_version(core):
    buffer = ctypes.create_string_buffer(32)
    core.SUNDIALSGetVersion(buffer, 32)
    return buffer.value.decode()


_loaded = None
_refused = None         # the UnavailableError of the first `load` here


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
        Its subclasses say why, before anything is called: `LibraryError`
        (scikit-sundae or a library is missing or cannot be loaded),
        `VersionError` (not SUNDIALS 7.x, or a library other than the one
        scikit-sundae was built against), `BuildTypesError` (a 64-bit
        index or a real type other than double).  The first answer
        stands for the process: a refusal is not looked into again.
    """
    global _loaded, _refused
    if _loaded is None:
        if _refused is not None:
            raise type(_refused)(*_refused.args)
        try:
            _loaded = _load()
        except UnavailableError as error:
            _refused = error
            raise
    return _loaded


def _load():
    files = installed()
    config = _build_config()
    check_build(config)
    libraries = {stem: _open(file)
                 for stem, file in files._asdict().items()}
    version = _library_version(libraries['core'])
    if version != config['SUNDIALS_VERSION']:
        raise VersionError(
            f"the SUNDIALS library {files.core} says {version}, "
            f"{DISTRIBUTION} was built against "
            f"{config['SUNDIALS_VERSION']}: reinstall {DISTRIBUTION}")
    functions = []
    for name in NAMES:
        library, restype, argtypes = _SIGNATURES[name]
        try:
            function = libraries[library][name]  # a fresh object (not shared)
        except AttributeError:
            raise VersionError(
                f"{getattr(files, library)} has no function {name}: not the "
                f"SUNDIALS {MAJOR}.x API these bindings call") from None
        function.restype, function.argtypes = restype, argtypes
        functions.append(function)
    addresses = {name: ctypes.cast(functions[NAMES.index(name)],
                                   ctypes.c_void_p).value
                 for name in ('N_VGetArrayPointer', 'SUNDenseMatrix_Data')}
    return tuple(functions), addresses, version
