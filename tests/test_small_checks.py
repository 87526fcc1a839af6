"""The smaller mistakes, refused before the run, naming the argument:
a complex adaptation gain, estimates that are not a dict, an executor
that cannot run anything."""

import concurrent.futures as cf
import warnings

import numpy as np
import pytest

import blocks
import systems
from systems import simulate, sweep

from .conftest import CALLS, counted

TIMEPTS, V = systems.setpoint_steps([0.5], hold=0.5)
LAW = (5, 5, 20, 100, 1, 1)          # c1, c2, k1, k2, d1, gamma_p
@pytest.mark.parametrize('Gamma', [(1 + 1j) * np.eye(3), [1, 1j, 1],
                                   1 + 1j])
def test_a_complex_adaptation_gain_is_refused_naming_it(Gamma):
    """float() would keep the real part of a complex matrix, warning
    only; a complex scalar was refused already."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(TypeError, match="'Gamma' must be real"):
            blocks.adaptive_law(*LAW, Gamma)
        loop = systems.adaptive_loop(ideal_current=True, monitor=False)
        with pytest.raises(TypeError, match="'Gamma' must be real"):
            simulate(loop, TIMEPTS, V, params={'Gamma': Gamma})
        with pytest.raises(TypeError, match="'Gamma' must be real"):
            sweep({'adaptive': loop}, [{'Gamma': Gamma}], TIMEPTS, V,
                  progress=False, measure=counted)
    assert CALLS == []


ESTIMATES = [0.14, 17.8, 7.8]          # a list, not {'a1': ..., ...}


@pytest.mark.parametrize('call', ['simulate', 'initial_state', 'sweep',
                                  'sweep without a law'])
def test_estimates_that_are_not_a_dict_are_refused_naming_them(call):
    adaptive = systems.adaptive_loop(ideal_current=True, monitor=False)
    runs = {
        'simulate': lambda: simulate(adaptive, TIMEPTS, V,
                                     estimates=ESTIMATES),
        'initial_state': lambda: systems.initial_state(adaptive, ESTIMATES),
        'sweep': lambda: sweep({'adaptive': adaptive}, [{}], TIMEPTS, V,
                               estimates=ESTIMATES, progress=False,
                               measure=counted),
        # applied to no loop, but a mistake all the same
        'sweep without a law': lambda: sweep(
            {'pid': systems.pid_loop()}, [{}], TIMEPTS, V,
            estimates=ESTIMATES, progress=False, measure=counted)}
    with pytest.raises(TypeError, match=r"estimates must be a dict.*list"):
        runs[call]()
    assert CALLS == []


def _shut(pool):
    pool.shutdown()
    return pool


@pytest.mark.parametrize('make', [
    lambda: _shut(cf.ThreadPoolExecutor(1)),
    lambda: _shut(cf.ProcessPoolExecutor(1))],
    ids=['thread pool', 'process pool'])
def test_a_pool_that_is_shut_down_is_refused_before_any_run(make):
    with pytest.raises(ValueError, match='Executor is shut down'):
        sweep({'pid': systems.pid_loop()}, [{}], TIMEPTS, V,
              executor=make(), progress=False, measure=counted)
    assert CALLS == []


def test_a_closed_dask_client_is_refused_before_any_run():
    distributed = pytest.importorskip('distributed')
    client = distributed.Client(processes=False, n_workers=1,
                                threads_per_worker=1,
                                dashboard_address=None)
    executor = client.get_executor(pure=False)
    client.close()
    for given in (client, executor):
        with pytest.raises(ValueError, match=r"executor \w+ is a Dask "
                           r"client that is not running \(status 'closed'"):
            sweep({'pid': systems.pid_loop()}, [{}], TIMEPTS, V,
                  executor=given, progress=False, measure=counted)
    assert CALLS == []
