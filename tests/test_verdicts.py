"""Verdicts that cannot mislead (issue 26): verify's report and worst_case.

Each case of the issue is a test: the report's table keeps its own
columns and shows the value each run used; an empty grid, a repeated
label and an ambiguous check are refused; the search starts from the
grid as given; an error inside a search reaches the caller as itself;
an unknown name in the bounds names the factors.
"""

import stat

import numpy as np
import pytest

import systems
from systems.errors import StoreError, UnknownNameError
from systems.loops.variations import loop_value, run_value, run_values
from systems.requirements import peak
from systems.requirements.report import VerifyReport
from systems.requirements.worst_plant import box_variant

T, V = systems.setpoint_steps([1.0, 0.0], 1.5)
CURRENT = peak('i', 10.0)
GRID = systems.physical_grid(payload=[0, 1, 3])


@pytest.fixture(scope='module')
def pid():
    return systems.pid_loop()


@pytest.fixture
def no_run(monkeypatch):
    """verify's and worst_case's sweeps fail the test: a refusal must come
    before any run."""
    def sweep(*args, **kwargs):
        pytest.fail('a run started before the arguments were refused')
    monkeypatch.setattr('systems.requirements.verification.sweep', sweep)
    monkeypatch.setattr('systems.requirements.worst_plant.sweep', sweep)


# -- 1. the table tells the truth or refuses --------------------------------

@pytest.mark.parametrize('name', ['error', 'loop', 'variant', 'payload'])
def test_a_requirement_named_as_a_column_is_refused(pid, name, no_run):
    # It used to replace the column without a word ('error' then held
    # None for margins 9.6 and 9.04; 'loop' the voltage margins).
    with pytest.raises(ValueError, match=f"requirement '{name}' would "
                                         "share its column"):
        systems.verify({'pid': pid}, GRID, T, V,
                       {name: CURRENT, 'voltage': peak('u', 24.0)})


def test_a_factor_named_as_a_column_of_the_table_is_refused(pid, no_run):
    variant = systems.Variant({'pid_kd': 2.0}, {'loop': 2.0}, 'odd')
    with pytest.raises(ValueError, match="a variant sets 'loop'"):
        systems.verify({'pid': pid}, [variant], T, V, [CURRENT])


def test_each_parameter_column_shows_the_value_the_run_used(pid):
    heavy, stiff = systems.physical_variant(payload=2), \
        box_variant({'pid_kd': 3.0})
    report = systems.verify({'pid': pid}, [heavy, stiff], T, V,
                            {'c': CURRENT})
    table = report.to_dataframe().set_index('variant')
    assert list(table.columns) == ['loop', 'payload', 'pid_kd', 'c',
                                   'error']
    nominal_kd = loop_value(pid, 'pid_kd')
    assert nominal_kd == pytest.approx(1.5227, abs=1e-4)
    # The PID on the heavy arm ran its own pid_kd, not 1.0 as the table
    # used to say; on the box variant, 3.
    assert table.loc['payload x2', 'pid_kd'] == nominal_kd
    assert table.loc['pid_kd=3', 'pid_kd'] == 3.0
    # The box variant ran the nominal plant: payload 1.
    assert table.loc['pid_kd=3', 'payload'] == 1.0
    assert table.loc['payload x2', 'payload'] == 2
    assert np.array_equal(table['c'].to_numpy(), report.margins[0, :, 0])
    # A loop without the parameter: unknown, not 1.
    adaptive = systems.adaptive_loop(monitor=False)
    assert np.isnan(run_values(adaptive, heavy, ['pid_kd'])['pid_kd'])


def test_a_factor_of_a_loop_of_another_plant_is_not_called_nominal():
    heavier = systems.pid_loop(plant=dict(systems.physical_variant(
        payload=2)))
    variant = box_variant({'pid_kd': 3.0})      # runs the loop's own plant
    assert np.isnan(run_values(heavier, variant, ['payload'])['payload'])
    nominal = systems.pid_loop()
    assert run_values(nominal, variant, ['payload'])['payload'] == 1.0


# -- an empty grid ------------------------------------------------------------

def test_an_empty_grid_is_refused_before_any_run(pid, no_run):
    # It used to pass (passed == True) and crash summary() and worst().
    with pytest.raises(ValueError, match=r'variants is empty.*\[\{\}\]'):
        systems.verify({'pid': pid}, [], T, V, [CURRENT])
    filtered = [v for v in GRID if v.factors['payload'] > 5]
    with pytest.raises(ValueError, match='variants is empty'):
        systems.verify({'pid': pid}, filtered, T, V, [CURRENT])
    with pytest.raises(ValueError, match='loops is empty'):
        systems.verify({}, GRID, T, V, [CURRENT])


def test_a_report_of_nothing_cannot_be_made():
    with pytest.raises(ValueError, match='0 variants'):
        VerifyReport.from_records([], ['pid'], [], (('c', CURRENT),), None)


# -- labels -------------------------------------------------------------------

def test_a_variant_without_factors_is_described_not_called_nominal():
    assert systems.Variant({'sign_b0': -1}).label == 'sign_b0=-1'
    assert systems.Variant({}).label == 'nominal'
    assert systems.physical_variant().label == 'nominal'
    assert systems.physical_variant(payload=1, friction=1).label == 'nominal'


def test_labels_carry_the_digits_that_tell_variants_apart():
    # box_variant kept 4 digits: 'payload x3' twice.
    near, three = box_variant({'payload': 2.99996}), box_variant(
        {'payload': 3.0})
    assert near.label == 'payload x2.99996' and three.label == 'payload x3'
    assert box_variant({'payload': 2.999999999999}).label != three.label
    # The last bits of a linspace are not shown.
    labels = [v.label for v in systems.physical_grid(
        payload=np.linspace(0, 3, 11))]
    assert labels[1] == 'payload x0.3' and len(set(labels)) == 11
    randoms = systems.random_variants(50, payload=(2.9999, 3.0))
    assert len({v.label for v in randoms}) == 50


def test_a_label_given_twice_is_refused_before_any_run(pid, no_run):
    twice = [systems.physical_variant(),
             systems.Variant({'pid_kd': 3.0}, {}),       # also 'nominal'
             systems.physical_variant(payload=3)]
    with pytest.raises(ValueError,
                       match=r"labels repeat \('nominal': variants \[0, 1"):
        systems.verify({'pid': pid}, twice, T, V, {'c': CURRENT})


def fake_report(variants, margins):
    """A report of made-up margins (one loop 'pid', requirement 'c')."""
    records = [{'loop': 'pid', 'index': j, 'ok': True,
                'metrics': {'c': margin}}
               for j, margin in enumerate(margins)]
    return VerifyReport.from_records(records, ['pid'], variants,
                                     (('c', CURRENT),), None)


def test_check_refuses_an_ambiguous_label_listing_the_candidates():
    report = fake_report([systems.physical_variant(),
                          systems.Variant({'pid_kd': 3.0}, {}, 'nominal')],
                         [1.0, -1.0])
    # check used to report the first, passing one; the failing one could
    # not be reached by its label.
    with pytest.raises(ValueError, match='ambiguous') as info:
        report.check('pid', 'nominal', 'c')
    assert '0 (nominal; overrides a1, a2, a3, a4, a5, b0)' in str(info.value)
    assert '1 (nominal; overrides pid_kd)' in str(info.value)
    assert not report.check('pid', 1, 'c').passed
    assert report.check('pid', -2, 'c').passed
    with pytest.raises(IndexError, match='has 2 variants'):
        report.check('pid', 2, 'c')
    with pytest.raises(UnknownNameError, match="'heavy'"):
        report.check('pid', 'heavy', 'c')


def test_the_documented_suite_cannot_pass_on_an_empty_or_ambiguous_grid(
        pid, no_run):
    # The suite of docs/own_controller.md: verify in a test (and a
    # fixture), then one case per label.  An empty grid fails the first
    # (pytest skips a parametrization over no label); a repeated label
    # fails both.
    requirements = {'current <= 10 A': CURRENT}
    for grid in ([], [systems.physical_variant(),
                      systems.physical_variant(payload=1)]):
        with pytest.raises(ValueError):
            systems.verify({'mine': pid}, grid, T, V, requirements)
    labels = [v.label for v in GRID]
    assert len(set(labels)) == len(labels) == 3


# -- 2. the search compares with the grid as given --------------------------

@pytest.mark.parametrize('method', ['differential_evolution', 'random'])
def test_the_grid_is_searched_as_given(pid, method):
    box = {'payload': (0, 3), 'pid_kd': (0.5, 3)}
    as_given = systems.verify({'pid': pid}, GRID, T, V, {'c': CURRENT},
                              resolution=None)
    result = systems.worst_case(pid, CURRENT, box, T, V, budget=5,
                                grid=GRID, method=method, resolution=None)
    # Each grid variant sits at the loop's pid_kd (it used to sit at 1.0,
    # plants the grid never held).
    assert np.array_equal(result.points[:3, 1],
                          [loop_value(pid, 'pid_kd')] * 3)
    assert np.array_equal(result.points[:3, 0], [0, 1, 3])
    assert np.array_equal(result.history[:3], as_given.margins[0, :, 0])
    assert result.grid_margin == as_given.margins.min()
    assert result.evaluations == 5


def test_a_grid_point_outside_the_box_is_refused_not_dropped(pid, no_run):
    # The loop's pid_kd (1.523) lies below the box: every grid variant
    # sits outside it (they used to be dropped without a word).
    with pytest.raises(ValueError, match=r"3 of the grid's 3 variants lie "
                       r"outside the box: 'payload x0' \(pid_kd 1\.52274 "
                       r"\(the loop's\) is outside \[2, 3\]\)"):
        systems.worst_case(pid, CURRENT, {'payload': (0, 3),
                                          'pid_kd': (2, 3)}, T, V,
                           budget=5, grid=GRID)
    with pytest.raises(ValueError, match=r"'payload x5' \(payload 5 is "
                                         r"outside \[0, 3\]\)"):
        systems.worst_case(pid, CURRENT, {'payload': (0, 3)}, T, V,
                           budget=5,
                           grid=systems.physical_grid(payload=[1, 5]))
    # A factor the box does not search, set otherwise than nominal.
    with pytest.raises(ValueError, match=r"'friction x5' \(sets friction "
                                         r"x5, which bounds do not search"):
        systems.worst_case(pid, CURRENT, {'payload': (0, 3)}, T, V,
                           budget=5, grid=systems.physical_grid(
                               payload=[1], friction=[1, 5]))


def test_an_empty_grid_or_one_beyond_the_budget_is_refused(pid, no_run):
    box = {'payload': (0, 3)}
    with pytest.raises(ValueError, match='grid is empty'):
        systems.worst_case(pid, CURRENT, box, T, V, budget=5, grid=[])
    with pytest.raises(ValueError, match='more than budget=5 runs'):
        systems.worst_case(pid, CURRENT, box, T, V, budget=5,
                           grid=systems.physical_grid(
                               payload=np.linspace(0, 3, 6)))


# -- 3. errors inside a search are themselves --------------------------------

METHODS = ['differential_evolution', 'random']


@pytest.mark.parametrize('method', METHODS)
def test_a_value_error_inside_the_search_is_raised_as_itself(pid, method):
    # A gain the PID refuses below 0: raised by the first generation's
    # sweep (scipy used to turn it into its RuntimeError 'The map-like
    # callable must be of the form f(func, iterable)...').
    with pytest.raises(ValueError, match="'pid_kp' must be nonnegative") \
            as info:
        systems.worst_case(pid, CURRENT, {'pid_kp': (-5, 5)}, T, V,
                           budget=5, method=method)
    assert not isinstance(info.value, RuntimeError)


@pytest.mark.parametrize('method', METHODS)
def test_a_store_error_inside_the_search_is_raised_as_itself(pid, method,
                                                             tmp_path):
    store = tmp_path / 'search.db'
    systems.verify({'pid': pid}, [{}], T, V, [CURRENT], store=store)
    store.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
    with pytest.raises(StoreError, match='is read-only') as info:
        systems.worst_case(pid, CURRENT, {'payload': (0, 3)}, T, V,
                           budget=5, method=method, store=store)
    assert type(info.value) is StoreError


def test_a_factor_bound_below_zero_is_refused_before_any_run(pid, no_run):
    with pytest.raises(ValueError, match="bounds of 'payload' must be 0 "
                                         "or more"):
        systems.worst_case(pid, CURRENT, {'payload': (-1, 3)}, T, V,
                           budget=5)


# -- 4. an unknown name in the bounds names the factors ----------------------

def test_an_unknown_factor_names_the_factors_and_the_closest(pid, no_run):
    with pytest.raises(UnknownNameError) as info:
        systems.worst_case(pid, CURRENT, {'mass': (0, 3)}, T, V, budget=5)
    message = str(info.value)
    for factor in ('payload', 'friction', 'resistance'):
        assert factor in message
    assert 'payload mass M0' in message and 'pid_kd' in message
    with pytest.raises(UnknownNameError,
                       match="'paylod': did you mean 'payload'"):
        systems.worst_case(pid, CURRENT, {'paylod': (0, 3)}, T, V,
                           budget=5)


def test_a_searched_parameter_keeps_the_loops_plant():
    # A box of a gain alone searches the loop's own plant (box_variant
    # used to set the nominal plant over it).
    variant = box_variant({'pid_kd': 2.0})
    assert dict(variant) == {'pid_kd': 2.0}
    assert variant.factors == {'pid_kd': 2.0}
    heavier = systems.pid_loop(plant=dict(systems.physical_variant(
        payload=2)))
    assert run_value(heavier, variant, 'a2') == loop_value(heavier, 'a2') \
        == systems.physical_variant(payload=2)['a2']
    # With a factor the variant sets the whole plant, as the factor says.
    assert box_variant({'payload': 1.0, 'pid_kd': 2.0})['a2'] == \
        systems.physical_variant()['a2']


def test_the_heat_map_places_each_run_at_the_levels_it_used():
    """A gain-only variant runs the nominal arm on the nominal loop (payload
    x1), and a heavier loop's own arm on that loop: the heat map's table
    places the first at payload 1 and leaves the second out (its levels
    are not known), where it used to put both at 1."""
    from systems.figures.margins import factor_table
    t, v = systems.setpoint_steps([0.5], 0.5)
    heavy = systems.pid_loop(plant=systems.plant_parameters(
        M0=2 * systems.NOMINAL_PHYSICAL['M0']))
    report = systems.verify(
        {'pid': systems.pid_loop(), 'heavy': heavy},
        [systems.physical_variant(payload=0.0), box_variant({'pid_kd': 3.0})],
        t, v, {'amps': systems.requirements.peak('i', 15)})
    xs, ys, table = factor_table(report, 'amps', 'payload', 'friction')
    assert (xs, ys) == ([0.0, 1.0], [1.0])
    np.testing.assert_array_equal(table[:, 0, 0], report.margins[:, 0, 0])
    assert table[0, 0, 1] == report.margins[0, 1, 0]
    assert np.isnan(table[1, 0, 1])
