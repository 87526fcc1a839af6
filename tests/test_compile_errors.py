"""A kernel that numba cannot compile is the user's error, named.

Whatever numba refuses (a tuple of the wrong length, a helper not marked
`blocks.jitable`, complex values) raises one `KernelCompileError` that
names the block, the kernel function, numba's reason in a line and the
way out; with ``path='auto'`` the loop runs on the numpy path instead,
with a warning naming the block.  A kernel that returns too many or too
few values is refused on every path by `blocks.KernelReturnError`.
"""

import warnings

import pytest

import blocks
import systems
from systems.simulation import compiled

#: Compiling, the same whichever compiled route then runs (left out of
#: the pass with SUNDIALS hidden).
pytestmark = pytest.mark.compiling

TIMEPTS, V = systems.setpoint_steps([0.0, 0.4], hold=1.0)


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv('INTERLACED_CACHE', str(tmp_path / 'cache'))


def _double(x):                 # a helper not marked @blocks.jitable
    return 2.0 * x


def _too_few(t, yr, theta, K):
    return ()


def _too_many(t, yr, theta, K):
    return (K * (yr - theta), 1.0)


def _unmarked(t, yr, theta, K):
    return (_double(K * (yr - theta)),)


def _complex(t, yr, theta, K):
    return (K * (yr - theta) * (1.0 + 0.0j),)


def _bare(t, yr, theta, K):       # a number, not a tuple of one
    return K * (yr - theta)


def _pi_output(t, z, yr, theta, K):
    return (K * (yr - theta) + z,)


def _update_too_many(t, z, yr, theta, K):
    return (yr - theta, 0.0)


def _fused_too_few(t, z, yr, theta, K):
    return ((K * (yr - theta) + z,), ())


def _block(case):
    name = f"user_{case}"
    if case == 'update too many':
        kernel = blocks.Kernel(params=('K',), output=_pi_output,
                               update=_update_too_many)
    elif case == 'fused too few':
        kernel = blocks.Kernel(params=('K',),
                               output_and_update=_fused_too_few)
    else:
        kernel = blocks.Kernel(params=('K',), output={
            'too few': _too_few, 'too many': _too_many,
            'unmarked helper': _unmarked, 'complex': _complex,
            'bare number': _bare}[case])
    stateful = case in ('update too many', 'fused too few')
    return blocks.Block(kernel, inputs=['yr', 'theta'], outputs=['i_ref'],
                        states=['z'] if stateful else None,
                        params={'K': 8.0}, name=name.replace(' ', '_'))


#: Case -> (kernel function, what it miscounts or None).
CASES = {
    'too few': (_too_few, 'outputs'),
    'too many': (_too_many, 'outputs'),
    'update too many': (_update_too_many, 'derivatives'),
    'fused too few': (_fused_too_few, 'derivatives'),
    'unmarked helper': (_unmarked, None),
    'complex': (_complex, None),
    'bare number': (_bare, None),
}
COUNTS = [case for case, (_, what) in CASES.items() if what]
#: What every path refuses (the count, complex values, a bare number);
#: only the unmarked helper is numba's concern alone.
REFUSED = [case for case in CASES if case != 'unmarked helper']

needs_numba = pytest.mark.skipif(
    compiled.unavailable() is not None,
    reason=f"compiled path unavailable: {compiled.unavailable()}")


@needs_numba
@pytest.mark.parametrize('case', CASES)
def test_what_numba_refuses_is_named(case):
    block = _block(case)
    function, what = CASES[case]
    loop = systems.closed_loop(block)
    with pytest.raises(systems.errors.KernelCompileError) as info:
        systems.simulate(loop, TIMEPTS, V, path='compiled')
    error = info.value
    assert (error.block, error.function) == (block.name, function.__name__)
    assert error.reason and '\n' not in error.reason
    assert error.remedy in str(error) and len(str(error)) < 400
    if case != 'bare number':
        assert isinstance(error, blocks.KernelReturnError) == bool(what)
    if what:
        assert what in error.reason and 'exactly' in error.remedy


@needs_numba
@pytest.mark.parametrize('case', CASES)
def test_auto_runs_such_a_loop_on_the_numpy_path_with_a_warning(case):
    block = _block(case)
    loop = systems.closed_loop(block)
    with pytest.warns(UserWarning, match=f"'{block.name}'"):
        assert systems.simulation.routes.choose(loop).path == 'numpy'
    if case in REFUSED:         # refused there too, naming the block
        with pytest.warns(UserWarning, match=f"'{block.name}'"), \
                pytest.raises(blocks.KernelError) as info:
            systems.simulate(loop, TIMEPTS, V)
        assert info.value.block == block.name
        return
    with pytest.warns(UserWarning, match=f"'{block.name}'"):
        auto = systems.simulate(loop, TIMEPTS, V)
    numpy = systems.simulate(loop, TIMEPTS, V, path='numpy')
    assert (auto.states == numpy.states).all()


@pytest.mark.parametrize('path', ['numpy', 'python-control'])
@pytest.mark.parametrize('case', REFUSED)
def test_a_kernel_that_returns_no_real_tuple_is_refused_on_every_path(
        case, path):
    block = _block(case)
    function, what = CASES[case]
    loop = systems.closed_loop(block)
    refused = blocks.KernelReturnError if what or case == 'bare number' \
        else blocks.KernelError
    with warnings.catch_warnings():
        warnings.simplefilter('error')      # no ComplexWarning: an error
        with pytest.raises(refused) as info:
            systems.simulate(loop, TIMEPTS, V, path=path)
    error = info.value
    assert (error.block, error.function) == (block.name, function.__name__)
    assert (what or {'complex': 'complex', 'bare number': 'not a tuple'}[
        case]) in error.reason


@pytest.mark.parametrize('case', REFUSED)
def test_such_a_kernel_is_refused_in_a_batch(case):
    block = _block(case)
    loop = systems.closed_loop(block)
    with pytest.raises(blocks.KernelError, match=block.name):
        systems.simulate_batch(loop, TIMEPTS, V, [{'K': 8.0}, {'K': 4.0}],
                               path='numpy')


def test_the_errors_come_back_whole_from_worker_processes():
    """A sweep's workers send errors back pickled: the attributes stay."""
    import pickle
    errors = [blocks.KernelReturnError.of('user_p', _too_many, 'outputs',
                                          2, 1),
              systems.errors.KernelCompileError('user_p', '_unmarked', 'why',
                                          'the way out')]
    for error in errors:
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error)
        assert (back.block, back.function, back.reason, back.remedy) == (
            error.block, error.function, error.reason, error.remedy)
        assert str(back) == str(error)
