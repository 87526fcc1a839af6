"""The compiled path: a loop's kernels and its diagram, in numba.

A loop whose every block has a kernel (`blocks.Kernel`; all of the
toolbox's blocks but the angle sensor have one) compiles here: its
right-hand side is generated from the interconnect (`codegen`), compiled
by numba together with the blocks' own kernel functions (the same
functions python-control calls through the blocks' thin wrappers: each
equation is written once), and `runtime` holds the compiled machinery
the solvers' drivers share (CVODE's driver among them, over SUNDIALS'
libraries, `sundials`).  Which solver integrates a compiled loop is the
routes' concern (`systems.simulation.routes`): this package knows no
route.  Compiling a loop structure takes seconds once, and numba's cache
keeps it across processes (`cache`).

Modules, by job:

* `codegen`: the generated module's text, from the loop's diagram;
* `kernels`: the blocks' kernel functions made numba functions;
* `cache`: the cache folder, writing and importing generated modules;
* `failures`: what numba refuses, named (`KernelCompileError`);
* `loop`: `compile_kernels` and the `KernelLoop` a route integrates;
* `runtime`: CVODE's driver and the helpers of every compiled run;
* `sundials`: ctypes bindings to SUNDIALS' CVODE.

The compiled path is switched off by the environment variable
``INTERLACED_COMPILED=0`` (`ENVIRONMENT`), SUNDIALS alone hidden by
``INTERLACED_SUNDIALS=0`` (`SUNDIALS_ENVIRONMENT`).  Where numba cannot be
imported, `unavailable` says why and the toolbox runs on the numpy path
(`systems.simulation.numpy_path`).
"""

import importlib.util
import os

from systems import lazy

__all__ = ['unavailable', 'sundials_unavailable', 'switched_off',
           'compile_kernels', 'clear_cache', 'ENVIRONMENT',
           'SUNDIALS_ENVIRONMENT']

#: The environment variable that switches the compiled path off (``0``,
#: ``false``, ``no`` or ``off``).
ENVIRONMENT = 'INTERLACED_COMPILED'

#: The environment variable that hides SUNDIALS alone, as on a machine
#: without it (the CVODE route's; the odeint route runs instead).
SUNDIALS_ENVIRONMENT = 'INTERLACED_SUNDIALS'

_reason = None
_checked = False


def switched_off(variable):
    """Whether the environment variable `variable` switches something off
    (``0``, ``false``, ``no`` or ``off``, any case; unset: on)."""
    return os.environ.get(variable, '1').strip().lower() in (
        '0', 'false', 'no', 'off')


def unavailable():
    """Why the compiled path cannot run here, or None where it can.

    It needs numba (and its own switch, `ENVIRONMENT`, on); SUNDIALS is
    the concern of the CVODE route only (`systems.simulation.routes.cvode`).
    Whether numba is installed is read without importing it (a quarter
    of a second); a numba that is installed but fails to import is found
    when a loop first compiles (`compile_kernels`), and said here from
    then on.
    """
    global _reason, _checked
    if switched_off(ENVIRONMENT):
        return f"switched off by {ENVIRONMENT}={os.environ[ENVIRONMENT]}"
    if not _checked:
        _checked = True
        if importlib.util.find_spec('numba') is None:
            _reason = "ModuleNotFoundError: No module named 'numba'"
    return _reason


def _import_numba():
    """numba imported; where it fails, the reason `unavailable` gives."""
    global _reason
    try:
        import numba  # noqa: F401
    except ImportError as error:
        _reason = f"{type(error).__name__}: {error}"
    return _reason


def sundials_unavailable(load=True):
    """Why SUNDIALS' CVODE cannot be used here (hidden by
    `SUNDIALS_ENVIRONMENT`, or its libraries not loaded: `sundials.load`),
    or None where it can.

    With `load` False, only whether the libraries are installed
    (`sundials.installed`: at once, where loading them and checking
    their build imports scikit-sundae, half a second).
    """
    if switched_off(SUNDIALS_ENVIRONMENT):
        return (f"hidden by {SUNDIALS_ENVIRONMENT}="
                f"{os.environ[SUNDIALS_ENVIRONMENT]}")
    from systems.simulation.compiled import sundials
    try:
        sundials.load() if load else sundials.installed()
    except ImportError as error:
        return f"{type(error).__name__}: {error}"
    return None


def clear_cache():
    """Empty the cache folder (`cache.empty_folder`): generated modules and
    numba's cache of them; returns the count of files removed."""
    from systems.simulation.compiled.cache import empty_folder
    return empty_folder()


def compile_kernels(loop):
    """The loop's compiled form, a `loop.KernelLoop`.

    Raises
    ------
    RouteNotApplicableError
        Where the compiled path cannot run here (`unavailable`), a block
        has no kernel, or the diagram has a cycle; ``reason`` says which.
    KernelCompileError
        Where numba refuses a kernel (a `RouteNotApplicableError`).
    """
    from systems.errors import RouteNotApplicableError
    reason = unavailable() or _import_numba()
    if reason is not None:
        raise RouteNotApplicableError(
            f"the compiled path is unavailable: {reason}")
    from systems.simulation.compiled.loop import kernel_loop
    return kernel_loop(loop)

__getattr__ = lazy.attributes(__name__)
