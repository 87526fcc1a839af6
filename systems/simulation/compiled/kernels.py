"""Kernels for numba: the blocks' own functions, compiled as they are.

A kernel (`blocks.Kernel`) is plain Python that numba compiles unchanged;
what it calls must be numba's too: numpy's elementwise functions and
arithmetic are, the helpers marked `blocks.jitable` are registered here
(``numba.extending.register_jitable``), and each kernel primitive
(`blocks.kernel.PRIMITIVES`, e.g. `blocks.saturate`) gets its scalar
implementation as numba's overload.  This happens once, before the first
loop is compiled, and again for helpers marked since.

Compiled code freezes the values a kernel reads, and numba's cache checks
only the time stamp of the file it compiled: a generated module is
therefore named by everything compiled into it (`sources_digest`).
"""

import functools
import hashlib
import inspect
import pathlib
import sys
from importlib.metadata import version

from blocks import identity
from blocks.kernel import JITABLE, PRIMITIVES

__all__ = ['register', 'sources_digest', 'toolbox_digest']

#: Helpers registered with numba, with their identity then: numba keeps
#: a registered helper's first compilation for the process.
_registered = {}


def _identity(helper):
    try:
        return identity.Walk().function(helper, 'a jitable helper')
    except identity.KernelIdentityError:
        return None


def register():
    """Make every `jitable` helper and primitive known to numba."""
    from numba.extending import overload, register_jitable
    for helper in JITABLE:
        if helper not in _registered:
            register_jitable(error_model='numpy')(helper)
            _registered[helper] = _identity(helper)
    for primitive, scalar in PRIMITIVES.items():
        if primitive not in _registered:
            signature = inspect.signature(primitive)
            # numba's overload wants the primitive's own argument names.
            names = ', '.join(signature.parameters)
            namespace = {'scalar': scalar}
            exec(f"def typer({names}):\n    return scalar\n", namespace)
            overload(primitive)(namespace['typer'])
            register_jitable(error_model='numpy')(scalar)
            _registered[primitive] = None
            _registered[scalar] = _identity(scalar)


def _check_registered(walk):
    """Refuse a registered helper that the walk reached changed."""
    for helper, known in list(_registered.items()):
        now = walk.reached(helper)
        if now is not None and known is not None and now != known:
            raise identity.KernelIdentityError(
                f"jitable helper {helper.__module__}.{helper.__qualname__} "
                "reads values that changed since numba compiled it in "
                "this process (numba keeps a helper's first compilation): "
                "run in a new process, or make the value a parameter of "
                "the block")


def _toolbox_files():
    """The toolbox's files whose code runs in (or writes) a generated
    module: this package, the stall rule's `systems.simulation.guard`, the
    kernel form and the identity rules of `blocks`."""
    here = pathlib.Path(__file__).parent
    return (*sorted(here.glob('*.py')), here.parent / 'guard.py',
            pathlib.Path(identity.__file__).parent / 'kernel.py',
            pathlib.Path(identity.__file__))


def _source_bytes(path):
    return pathlib.Path(path).read_bytes()


@functools.cache
def toolbox_digest():
    """A hash of `_toolbox_files` and of the versions of what compiles
    them (numba, llvmlite, numpy, Python); computed once per process
    (a changed toolbox file takes effect in a new process anyway)."""
    digest = hashlib.sha256(sys.version.encode())
    for name in ('numba', 'llvmlite', 'numpy'):
        digest.update(f"{name} {version(name)}\0".encode())
    for path in _toolbox_files():
        digest.update(f"{path.parent.name}/{path.name}\0".encode())
        digest.update(_source_bytes(path))
    return digest.hexdigest()


def sources_digest(functions):
    """A hash of all that a generated module compiles besides its text.

    The kernel functions' identities (`blocks.identity`: their code, the
    values of their closure cells and of the globals they read, every
    helper they reach, followed), and `toolbox_digest`: part of the
    module's name, since numba's cache checks only the time stamp of the
    file it compiled, not the values frozen into its machine code.

    Raises
    ------
    blocks.KernelIdentityError
        For a value a kernel reads that cannot be hashed faithfully, or a
        `jitable` helper that reads values changed since numba compiled
        it in this process.
    """
    walk = identity.Walk()
    tokens = [walk.function(fn, f"kernel function {fn.__qualname__!r}")
              for fn in functions]
    _check_registered(walk)
    return hashlib.sha256(
        f"{toolbox_digest()}|{identity.digest(tokens)}".encode()
    ).hexdigest()
