"""A record's key covers what its measure reads, so a resume never returns
what an earlier measure computed (systems.sweep, systems.sweeps.fingerprint).

Each case sweeps into a store, changes what the measure computes in a way
a user does (a helper module edited, a setting changed, a notebook cell
run again), sweeps again into the same store and must get what a fresh
sweep gives.
"""

import importlib
import sys
import textwrap

import pytest

import systems
from systems import sweep

TIMEPTS, V = systems.setpoint_steps([0.5], hold=1.0)
PID = {'pid': systems.pid_loop()}
KP = [{'kp': 20.0}, {'kp': 30.0}]

#: Measured runs (a module-level list: not part of a record's key).
CALLS = []


def values(records):
    return [r['metrics']['v'] for r in records]


def swept(measure, store=None, **options):
    return values(sweep(PID, KP, TIMEPTS, V, progress=False,
                        measure=measure, store=store, **options))


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """Write a module of the user's into `tmp_path` and import it;
    ``write(name, text)`` again edits and reloads it."""
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, 'dont_write_bytecode', True)

    def write(name, text):
        (tmp_path / f'{name}.py').write_text(textwrap.dedent(text))
        importlib.invalidate_caches()
        if name in sys.modules:
            return importlib.reload(sys.modules[name])
        module = importlib.import_module(name)
        monkeypatch.setitem(sys.modules, name, module)
        return module
    return write


HELPERS = '''
    import numpy as np


    def worst(theta):
        return float(np.{reduce}(theta))
'''


def test_a_resume_after_the_measures_helper_module_changed_recomputes(
        tmp_path, user_module):
    user_module('h1_helpers', HELPERS.format(reduce='max'))
    measure = user_module('h1_measure_helped', '''
        import h1_helpers


        def measure(resp):
            return {'v': h1_helpers.worst(resp.outputs['theta'])}
    ''').measure
    store = tmp_path / 'study.db'
    largest = swept(measure, store)
    user_module('h1_helpers', HELPERS.format(reduce='min'))
    resumed = swept(measure, store)
    assert resumed == swept(measure)
    assert resumed != largest


def test_a_resume_after_a_setting_the_measure_reads_changed_recomputes(
        tmp_path, user_module, monkeypatch):
    settings = user_module('h1_settings', 'SCALE = 1.0\n')
    measure = user_module('h1_measure_scaled', '''
        import h1_settings


        def measure(resp):
            return {'v': h1_settings.SCALE * float(resp.outputs['theta'][-1])}
    ''').measure
    store = tmp_path / 'study.db'
    once = swept(measure, store)
    monkeypatch.setattr(settings, 'SCALE', 2.0)
    resumed = swept(measure, store)
    assert resumed == swept(measure) == [2 * v for v in once]


NOTEBOOK = '''
import numpy as np


def worst(theta):
    return float(np.{reduce}(theta))


class Score:
    def __init__(self, weight):
        self.weight = weight

    def __call__(self, resp):
        return {{'v': self.weight * worst(resp.outputs['theta'])}}


measure = Score(1.0)
'''


def notebook_cell(reduce):
    """The notebook's cell run (again): a namespace like a kernel's."""
    namespace = {'__name__': '__main__'}
    exec(NOTEBOOK.format(reduce=reduce), namespace)
    return namespace['measure']


def test_a_notebooks_callable_object_is_keyed_by_its_methods(tmp_path):
    store = tmp_path / 'study.db'
    largest = swept(notebook_cell('max'), store)
    measure = notebook_cell('min')
    resumed = swept(measure, store)
    assert resumed == swept(measure)
    assert resumed != largest


def counted(resp):
    CALLS.append(1)
    return {'v': float(resp.outputs['theta'][-1])}


def test_the_declared_measure_version_is_part_of_the_key(tmp_path):
    CALLS.clear()
    store = tmp_path / 'study.db'
    swept(counted, store, measure_version='1')
    swept(counted, store, measure_version='1')        # resumed
    assert len(CALLS) == len(KP)
    swept(counted, store, measure_version='2')
    assert len(CALLS) == 2 * len(KP)
    with pytest.raises(TypeError, match='measure_version'):
        swept(counted, store, measure_version=2)


def test_an_object_of_the_notebooks_own_class_read_by_a_measure_is_keyed(
        tmp_path):
    namespace = {'__name__': '__main__'}
    exec("class Weights:\n"
         "    def __init__(self, w):\n"
         "        self.w = w\n"
         "weights = Weights(1.0)\n"
         "def measure(resp):\n"
         "    return {'v': weights.w * float(resp.outputs['theta'][-1])}\n",
         namespace)
    store = tmp_path / 'study.db'
    once = swept(namespace['measure'], store)
    namespace['weights'].w = 2.0
    resumed = swept(namespace['measure'], store)
    assert resumed == swept(namespace['measure']) == [2 * v for v in once]
