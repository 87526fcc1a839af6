"""A batch's responses one at a time: checked at once, made when read.

`systems.simulation.simulator.batch_responses` is what a sweep's task
reads (`systems.sweeps.tasks.run_task`): each response is measured as it
comes and let go.  What follows from that: the checks of
`simulate_batch` at the call, each response the one `simulate_batch`
gives, no run before it is asked for on the compiled path (where the
variants run one after the other), and a task whose batch breaks down
midway measures every variant once.
"""

import numpy as np
import pytest

import systems
from systems import UnknownNameError
from systems.analysis.metrics import metrics
from systems.simulation import simulator
from systems.simulation.options import SimulationOptions
from systems.simulation.routes import base, choice
from systems.sweeps import tasks

TIMEPTS, V = systems.setpoint_steps([1.0, 0.5], hold=1.0)
VARIANTS = [{'kp': 2.0}, {'kp': 3.0}, {'kp': 4.0}, {'kp': 5.0}]


def test_the_checks_come_at_the_call():
    with pytest.raises(UnknownNameError, match='kq'):
        simulator.batch_responses(systems.pid_loop(), TIMEPTS, V,
                                  [{'kp': 2.0}, {'kq': 1.0}])
    with pytest.raises(ValueError, match='batch_size'):
        simulator.batch_responses(systems.pid_loop(), TIMEPTS, V, VARIANTS,
                                  batch_size=0)


@pytest.mark.parametrize('method', [None, 'LSODA'],
                         ids=['default route', 'numpy batch'])
def test_each_response_is_the_one_of_simulate_batch(method):
    loop = systems.pid_loop()
    options = SimulationOptions(solve_ivp_method=method)
    streamed = list(simulator.batch_responses(loop, TIMEPTS, V, VARIANTS,
                                              options=options))
    together = systems.simulate_batch(loop, TIMEPTS, V, VARIANTS,
                                      solve_ivp_method=method)
    for a, b in zip(streamed, together, strict=True):
        assert a.params == b.params
        np.testing.assert_array_equal(a.outputs['theta'],
                                      b.outputs['theta'])


def test_a_compiled_run_is_made_when_it_is_read(monkeypatch):
    loop = systems.pid_loop()
    if choice.choose(loop, None, 'auto', warn=False).path != 'compiled':
        pytest.skip("the compiled path (variants one after the other) is "
                    "not the route here")
    made = []
    run = base.CompiledRoute.run

    def counted(self, *args):
        made.append(1)
        return run(self, *args)

    monkeypatch.setattr(base.CompiledRoute, 'run', counted)
    responses = simulator.batch_responses(loop, TIMEPTS, V, VARIANTS)
    assert made == []
    next(responses)
    assert len(made) == 1
    assert len(list(responses)) == len(VARIANTS) - 1


def test_a_batch_that_breaks_down_goes_on_one_by_one(monkeypatch):
    # The batch gives two responses, then fails with an error that is no
    # variant's result: the task measures those two, runs the other two
    # apart, and measures every variant once.
    loop = systems.pid_loop()
    real = simulator.batch_responses

    def breaking(*args, **kwargs):
        responses = real(*args, **kwargs)
        yield next(responses)
        yield next(responses)
        raise RuntimeError('the machine')

    measured = []

    def measure(resp):
        measured.append(resp.params['kp'])
        return metrics(resp)

    monkeypatch.setattr(tasks, 'batch_responses', breaking)
    task = tasks.Task(loop, measure, VARIANTS, TIMEPTS, V, None,
                      SimulationOptions())
    outcomes = tasks.run_task(task)
    assert measured == [variant['kp'] for variant in VARIANTS]
    assert all(isinstance(outcome, tasks.Finished) and outcome.seconds > 0
               for outcome in outcomes)
    monkeypatch.undo()
    for outcome, variant in zip(outcomes, VARIANTS, strict=True):
        alone = metrics(systems.simulate(loop, TIMEPTS, V, params=variant))
        assert outcome.value == pytest.approx(alone, rel=1e-9, abs=1e-12)
