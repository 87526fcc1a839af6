"""A kernel is compiled by what it computes: its identity (blocks.identity).

The compiled path freezes the values a kernel reads into machine code;
its generated module is named by the kernels' identities (code, closure
cells, the globals they read, the helpers they reach) and the toolbox's
own compiled sources, so that a run always gives what the kernels say
now, as the numpy path (which calls them) does.
"""

import importlib
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

import blocks
import systems
from blocks import identity
from systems.simulation import compiled

from .conftest import scaled_difference

#: Compiling, the same whichever compiled route then runs (left out of
#: the pass with SUNDIALS hidden).
pytestmark = pytest.mark.compiling

ROOT = Path(__file__).parents[1]
TIMEPTS, V = systems.setpoint_steps([1.0], hold=3.0)
TOLERANCE = 1e-5        # CVODE against LSODA at simulate's tolerances

needs_compiled = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")

#: Module-level values a kernel might read (see the refusal tests).
GAIN = 2.0
GAINS = [2.0]


def make(K):
    """A proportional controller whose gain is captured (a factory)."""
    def p_output(t, yr, theta):
        return (K * (yr - theta),)
    return blocks.Block(blocks.Kernel(params=(), output=p_output),
                        inputs=['yr', 'theta'], outputs=['i_ref'],
                        name='p_controller')


def theta(loop, path):
    return systems.simulate(loop, TIMEPTS, V, path=path).outputs['theta']


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv('INTERLACED_CACHE', str(tmp_path / 'cache'))
    return tmp_path / 'cache'


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """A module of the user's, written into `tmp_path` and imported."""
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, 'dont_write_bytecode', True)

    def write(name, text):
        (tmp_path / f'{name}.py').write_text(textwrap.dedent(text))
        importlib.invalidate_caches()
        module = importlib.import_module(name)
        monkeypatch.setitem(sys.modules, name, module)
        return module
    return write


CONTROLLER = '''
    import blocks

    GAIN = {gain!r}


    def p_output(t, yr, theta):
        return (GAIN * (yr - theta),)


    def loop():
        import systems
        return systems.closed_loop(blocks.Block(
            blocks.Kernel(params=(), output=p_output),
            inputs=['yr', 'theta'], outputs=['i_ref'], name='p'))
'''


@needs_compiled
def test_factory_loops_run_each_with_its_own_captured_gain(cache):
    loops = {K: systems.closed_loop(make(K)) for K in (2.0, 20.0)}
    runs = {K: theta(loop, 'compiled') for K, loop in loops.items()}
    for K, loop in loops.items():
        assert scaled_difference(theta(loop, 'numpy'), runs[K]) < TOLERANCE
    assert scaled_difference(runs[2.0], runs[20.0]) > 0.1


@needs_compiled
def test_a_module_constant_changed_in_one_process_is_followed(
        cache, user_module):
    module = user_module('h1_gain_kernel', CONTROLLER.format(gain=2.0))
    loop = module.loop()
    before = theta(loop, 'compiled')
    module.GAIN = 20.0
    after = theta(loop, 'compiled')
    assert scaled_difference(theta(loop, 'numpy'), after) < TOLERANCE
    assert scaled_difference(before, after) > 0.1
    module.GAIN = 2.0
    assert scaled_difference(before, theta(loop, 'compiled')) == 0.0


CHILD = '''
import sys
import h1_gain_kernel as m
import systems
TIMEPTS, V = systems.setpoint_steps([1.0], hold=3.0)
loop = m.loop()
for path in ('compiled', 'numpy'):
    print(systems.simulate(loop, TIMEPTS, V, path=path).outputs['theta'][-1])
'''


@pytest.mark.slow
@needs_compiled
def test_a_module_constant_edited_between_processes_is_followed(tmp_path):
    (tmp_path / 'child.py').write_text(CHILD)
    environment = {'INTERLACED_CACHE': str(tmp_path / 'cache'),
                   'PYTHONPATH': f"{tmp_path}:{ROOT}",
                   'PYTHONDONTWRITEBYTECODE': '1', 'PATH': ''}

    def run(gain):
        (tmp_path / 'h1_gain_kernel.py').write_text(
            textwrap.dedent(CONTROLLER.format(gain=gain)))
        out = subprocess.run([sys.executable, str(tmp_path / 'child.py')],
                             cwd=tmp_path, env=environment, check=True,
                             capture_output=True, text=True).stdout
        return [float(line) for line in out.split()]

    compiled_2, numpy_2 = run(2.0)
    compiled_20, numpy_20 = run(20.0)       # numba's cache holds GAIN = 2
    assert abs(compiled_2 - numpy_2) < TOLERANCE
    assert abs(compiled_20 - numpy_20) < TOLERANCE
    assert abs(compiled_2 - compiled_20) > 0.1


HELPED = '''
    import blocks

    GAIN = 2.0


    @blocks.jitable
    def gain_of(e):
        return GAIN * e


    def p_output(t, yr, theta):
        return (gain_of(yr - theta),)


    def loop():
        import systems
        return systems.closed_loop(blocks.Block(
            blocks.Kernel(params=(), output=p_output),
            inputs=['yr', 'theta'], outputs=['i_ref'], name='p'))
'''


@needs_compiled
def test_a_jitable_helpers_constant_changed_in_one_process_is_refused(
        cache, user_module):
    # numba keeps a registered helper's first compilation for the process:
    # a changed value it reads cannot be compiled anew, so it is refused.
    module = user_module('h1_helped_kernel', HELPED)
    loop = module.loop()
    before = theta(loop, 'compiled')
    module.GAIN = 20.0
    with pytest.raises(blocks.KernelIdentityError, match="gain_of.*new "
                       "process"):
        theta(loop, 'compiled')
    module.GAIN = 2.0
    assert scaled_difference(before, theta(loop, 'compiled')) == 0.0


@pytest.mark.parametrize('source', ['compiled/runtime.py', 'guard.py'])
def test_the_toolbox_compiled_sources_are_in_the_modules_name(
        source, monkeypatch):
    from systems.simulation.compiled import codegen, kernels
    loop = systems.closed_loop(make(2.0))
    before = codegen.plan(loop).digest
    read = kernels._source_bytes

    def edited(path):
        text = read(path)
        return text + b'\n# edited\n' if str(path).endswith(source) \
            else text
    try:
        monkeypatch.setattr(kernels, '_source_bytes', edited)
        kernels.toolbox_digest.cache_clear()
        assert codegen.plan(loop).digest != before
    finally:
        monkeypatch.undo()
        kernels.toolbox_digest.cache_clear()


def p_list_gain(t, yr, theta):
    return (GAINS[0] * (yr - theta),)


def p_constant_gain(t, yr, theta):
    return (GAIN * (yr - theta),)


def block_of(function):
    return blocks.Block(blocks.Kernel(params=(), output=function),
                        inputs=['yr', 'theta'], outputs=['i_ref'], name='p')


def test_a_kernel_reading_a_module_list_is_refused_when_built():
    with pytest.raises(blocks.KernelIdentityError,
                       match="p_list_gain.*'GAINS'.*list.*parameter"):
        block_of(p_list_gain)


def test_a_kernel_capturing_a_dict_is_refused_naming_the_cell():
    gains = {'K': 2.0}

    def p_output(t, yr, theta):
        return (gains['K'] * (yr - theta),)
    with pytest.raises(blocks.KernelIdentityError,
                       match="p_output.*closure cell 'gains'.*dict"):
        blocks.Kernel(params=(), output=p_output)


@needs_compiled
def test_a_constant_rebound_to_a_list_is_refused_when_compiled(
        cache, monkeypatch):
    loop = systems.closed_loop(block_of(p_constant_gain))
    theta(loop, 'compiled')
    monkeypatch.setitem(globals(), 'GAIN', [2.0])
    with pytest.raises(blocks.KernelIdentityError, match="'GAIN'"):
        theta(loop, 'auto')


# The identity's rules, function by function.

def identity_after(source, change=None):
    """The identity of ``f`` in a fresh namespace, after `change`."""
    namespace = {'__name__': 'h1_namespace', 'np': np}
    exec(textwrap.dedent(source), namespace)
    if change:
        change(namespace)
    return identity.function_identity(namespace['f'])


@pytest.mark.parametrize('source, change', [
    ('C = 2.0\ndef f(x): return C * x', lambda ns: ns.update(C=3.0)),
    ('C = 2\ndef f(x): return C * x', lambda ns: ns.update(C=2.0)),
    ('C = np.ones(2)\ndef f(x): return C[0] * x',
     lambda ns: ns['C'].__setitem__(0, 3.0)),
    ('C = (1.0, 2.0)\ndef f(x): return C[0] * x',
     lambda ns: ns.update(C=(1.0, 3.0))),
    ('def g(x): return max(x, 0.0)\ndef f(x): return g(x)',
     lambda ns: exec('def g(x): return min(x, 0.0)', ns)),
    ('def f(x, c=1.0): return c * x',
     lambda ns: setattr(ns['f'], '__defaults__', (2.0,))),
    ('def make(c):\n    def f(x): return c * x\n    return f\nf = make(1.0)',
     lambda ns: ns.update(f=ns['make'](2.0))),
    ('def f(x): return 2 * x', lambda ns: exec('def f(x): return 2.0 * x',
                                                 ns)),
])
def test_what_a_function_computes_changes_its_identity(source, change):
    assert identity_after(source) == identity_after(source)
    assert identity_after(source) != identity_after(source, change)


def test_a_users_module_is_followed_to_what_the_code_reads(user_module):
    settings = user_module('h1_settings', 'LIMIT = 1.0\nOTHER = 5.0\n')

    namespace = {'__name__': 'h1_namespace'}
    exec("import h1_settings\n"
         "def f(x): return min(x, h1_settings.LIMIT)\n", namespace)
    f = namespace['f']
    first = identity.function_identity(f)
    settings.OTHER = 6.0                      # not read: the same
    assert identity.function_identity(f) == first
    settings.LIMIT = 2.0
    assert identity.function_identity(f) != first


def test_mutually_recursive_functions_have_an_identity():
    namespace = {'__name__': 'h1_namespace'}
    exec("def f(n): return 0 if n == 0 else g(n - 1)\n"
         "def g(n): return f(n)\n", namespace)
    first = identity.function_identity(namespace['f'])
    assert identity.function_identity(namespace['f']) == first
    namespace['g'].__defaults__ = (1,)
    assert identity.function_identity(namespace['f']) != first


def test_installed_and_standard_modules_are_not_the_users():
    import json

    import control
    assert not identity.is_user_module(np)
    assert not identity.is_user_module(control)
    assert not identity.is_user_module(json)
    assert not identity.is_user_module(sys)
    assert identity.is_user_module(blocks)
    assert identity.is_user_module(sys.modules[__name__])
    assert identity.is_user_module(types.ModuleType('notebook'))
