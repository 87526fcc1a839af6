"""The block diagram is the loop's own connection structure."""

import systems
from systems.figures.block_diagram import plot_block_diagram, signal_edges


def test_edges_of_the_adaptive_loop():
    edges = signal_edges(systems.adaptive_loop())
    assert edges[('v (input)', 'reference')] == ['v']
    assert edges[('adaptive_law', 'kfilters')] == ['i_ref', 'n1', 'n2']
    assert edges[('arm', 'motor')] == ['omega']
    assert edges[('current_pi', 'motor')] == ['u']
    # The monitor observes and feeds nothing; no controller reads omega.
    assert not [key for key in edges if key[0] == 'monitor']
    for (_, destination), signals in edges.items():
        if destination in ('adaptive_law', 'kfilters'):
            assert 'omega' not in signals


def test_the_pid_loop_swaps_only_the_controller():
    adaptive = set(signal_edges(systems.adaptive_loop(monitor=False)))
    pid = set(signal_edges(systems.pid_loop()))
    plant = {('arm', 'motor'), ('motor', 'arm'), ('motor', 'current_pi'),
             ('current_pi', 'motor'), ('v (input)', 'reference')}
    assert plant <= adaptive and plant <= pid
    assert ('pid', 'current_pi') in pid


def test_plot_has_a_box_per_block():
    loop = systems.pid_loop()
    fig = plot_block_diagram(loop)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {b.name for b in loop.syslist} | {'v (input)'} <= texts
    assert 'pid_loop' in fig.axes[0].get_title()
