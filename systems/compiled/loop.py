"""A loop on the compiled path: its generated module and its runs.

`compile_kernels(loop)` generates the loop's module (`codegen`), writes it
to the cache folder under a name that hashes its text and every kernel's
source, imports it (numba compiles it on the first import and loads it
from its cache afterwards, in any process) and keeps it per loop object
and per structure: new parameter values, set-points, time grids or
initial states never recompile.
"""

import importlib.util
import os
import pathlib
import sys
import tempfile
import weakref

import control as ct
import numpy as np

import blocks

from . import codegen, kernels, runtime, sundials

__all__ = ['KernelLoop', 'compile_kernels', 'cache_folder', 'Run']

_by_loop = weakref.WeakKeyDictionary()
_by_digest = {}


def cache_folder():
    """Where generated modules (and numba's cache of them) are kept.

    ``INTERLACED_CACHE`` if set, else ``~/.cache/interlaced`` (or the
    system's temporary folder where the home folder is not writable).
    """
    given = os.environ.get('INTERLACED_CACHE')
    folder = pathlib.Path(given) if given else \
        pathlib.Path.home() / '.cache' / 'interlaced'
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    except OSError:
        folder = pathlib.Path(tempfile.gettempdir()) / 'interlaced-cache'
        folder.mkdir(parents=True, exist_ok=True)
        return folder


def _module(plan):
    """Import (or build) the generated module of a plan."""
    name = f"interlaced_loop_{plan.digest}"
    if name in sys.modules:
        return sys.modules[name]
    kernels.register()
    if all(codegen.importable(f) for _, f in plan.kernels):
        path = cache_folder() / f"{name}.py"
        if not path.exists():
            text = codegen.source(plan)
            handle, temporary = tempfile.mkstemp(dir=path.parent,
                                                 suffix='.tmp')
            with os.fdopen(handle, 'w') as file:
                file.write(text)
            os.replace(temporary, path)    # atomic: never half a module
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        return module
    module = type(sys)(name)
    module.__dict__.update({f"_{k}": f for k, f in plan.kernels})
    exec(compile(codegen.source(plan, injected=True), f"<{name}>", 'exec'),
         module.__dict__)
    sys.modules[name] = module
    return module


class Run:
    """What one compiled run gives back.

    Attributes
    ----------
    times : ndarray (m,)
        The times reached (all of `t_eval` unless the run stopped).
    states : ndarray (n, m)
    outputs : ndarray (noutputs, m)
    status : str
        A key of `runtime.STATUS`, or ``'solver'`` for a CVODE failure.
    flag : int
        CVODE's flag for a solver failure, else 0.
    t : float
        Time of a failure.
    state : int
        Index of the state at fault (bounds, not finite).
    value : float
        Its value there.
    steps, rhs_calls, jacobians : int
        The steps taken and CVODE's counters.
    not_finite : int
        Right-hand sides (or Jacobians) that were not finite, each refused
        to CVODE as a recoverable failure.
    """

    def __init__(self, times, states, outputs, info, not_finite=0):
        self.times, self.states, self.outputs = times, states, outputs
        code = int(info[0])
        names = {value: key for key, value in runtime.STATUS.items()}
        self.status = names.get(code, 'solver')
        self.flag = code if code < 0 else 0
        self.t, self.state, self.value = (float(info[1]), int(info[2]),
                                          float(info[3]))
        self.steps, self.rhs_calls, self.jacobians = (
            int(info[4]), int(info[5]), int(info[6]))
        self.not_finite = int(not_finite)


class KernelLoop:
    """A loop whose every block has a kernel, compiled with its diagram.

    Attributes
    ----------
    loop : InterconnectedSystem
    module : module
        The generated module (``evaluate``, ``rhs``, ``jacobian``,
        ``outputs``).
    """

    def __init__(self, loop, plan, module):
        self.loop, self.plan, self.module = loop, plan, module
        self._functions, self._addresses, _ = sundials.load()
        self._callbacks = (module.rhs.address, module.jacobian.address)

    def packed(self, params=None):
        """The packed parameter vector, python-control's merge applied.

        Each block gets ``{**block.params, **loop.params, **params}`` (as
        `control.input_output_response` gives it), packed by its kernel.
        """
        shared = {**self.loop.params, **(params or {})}
        P = np.empty(self.plan.nparams)
        for block, offset in zip(self.loop.syslist, self.plan.offsets,
                                 strict=True):
            own = blocks.declaration(block)
            values = own.pack({**block.params, **shared})
            P[offset:offset + len(values)] = values
        return P

    def run(self, timepts, inputs, x0, P, *, rtol, atol, bounds, budget,
            max_step=0.0, first_step=0.0, t_eval=None):
        """Integrate once; see `runtime.integrate` and `Run`.

        `inputs` is (ninputs, len(timepts)); `t_eval` (default `timepts`)
        must start at ``timepts[0]``.
        """
        T = np.ascontiguousarray(timepts, dtype=float)
        t_eval = T if t_eval is None else np.ascontiguousarray(
            t_eval, dtype=float)
        U = np.ascontiguousarray(inputs, dtype=float).reshape(
            self.loop.ninputs, T.size)
        buffer = runtime.pack_buffer(self._addresses, P, T, U)
        X = np.empty((t_eval.size, self.loop.nstates))
        info = np.zeros(len(runtime.INFO))
        filled = runtime.integrate(
            self._functions, *self._callbacks, buffer,
            np.ascontiguousarray(x0, dtype=float), t_eval, float(T[-1]),
            float(rtol), float(atol), float(max_step), float(first_step),
            np.asarray(bounds, dtype=float), float(budget), X, info)
        times, X = t_eval[:filled], X[:filled]
        Y = np.empty((self.loop.noutputs, filled))
        self.module.outputs(times, X, buffer, Y)
        return Run(times, X.T, Y, info, buffer[3])

    @staticmethod
    def failure(run):
        """What went wrong in a run that is not done, in words."""
        if run.status == 'setup':
            return "CVODE could not be set up (out of memory?)"
        meaning = sundials.FLAGS.get(run.flag, 'see the CVODE guide')
        message = (f"CVODE failed at t = {run.t:.4g} s after {run.steps} "
                   f"steps with flag {run.flag} ({meaning})")
        if run.not_finite:
            message += (f"; the right-hand side was not finite "
                        f"{run.not_finite} times (a block divided by zero "
                        "or returned inf or NaN: the other paths raise the "
                        "block's own error there)")
        return message

    def response(self, run, inputs, params):
        """The `TimeResponseData` of a run, as python-control labels it."""
        loop = self.loop
        U = np.asarray(inputs, dtype=float).reshape(loop.ninputs, -1)
        return ct.TimeResponseData(
            run.times, run.outputs, run.states, U[:, :run.times.size],
            params=params, issiso=loop.issiso(),
            output_labels=loop.output_labels, input_labels=loop.input_labels,
            state_labels=loop.state_labels, sysname=loop.name,
            title="Input/output response for " + loop.name,
            transpose=False, return_x=False, squeeze=None,
            success=run.status == 'done', message=run.status)


def compile_kernels(loop):
    """The loop's `KernelLoop`, compiled once per loop structure.

    Raises
    ------
    NotCompiledError
        Where a block has no kernel or the diagram has a cycle.
    sundials.UnavailableError
        Where CVODE's libraries cannot be loaded.
    """
    found = _by_loop.get(loop)
    if found is not None:
        return found
    plan = codegen.plan(loop)
    module = _by_digest.get(plan.digest)
    if module is None:
        module = _by_digest[plan.digest] = _module(plan)
    compiled = KernelLoop(loop, plan, module)
    _by_loop[loop] = compiled
    return compiled
