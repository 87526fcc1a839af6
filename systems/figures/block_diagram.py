"""The block diagram of a closed loop, drawn from the loop object itself.

`signal_edges` reads who feeds whom from the loop's signal names;
`plot_block_diagram` draws it the way a block diagram is drawn by hand:

* blocks stand in columns by their distance (in arrows) from the input
  ``v``, the forward path from ``v`` to the farthest block on the top
  row, the other blocks below;
* every arrow leaves its block on the right and enters the next one on
  the left; it turns only in the channels between the columns and runs
  back (or far ahead) in the corridors between the rows, on a track of
  its own: no arrow passes through a block or lies along another;
* each arrow's label (its signals) sits beside one of its horizontal
  runs, at the first place where it touches no arrow, no crossing, no
  block and no other label; where a label finds no such place, the
  channels are widened and the diagram laid out again.
"""

from itertools import pairwise

import matplotlib.pyplot as plt
from matplotlib.patches import FancyBboxPatch

__all__ = ['signal_edges', 'plot_block_diagram']

_INPUT = 'v (input)'
_BOX_FONT, _LABEL_FONT = 11, 8
_PAD = 0.12        # between a block's name and its frame [in]
_PITCH = 0.3       # between two ports of a block, two tracks of a channel
_TRACK = 0.38      # between two tracks of a corridor (a label between) [in]
_GAP = 0.25        # between a block and the nearest track [in]
_CLEAR = 0.05      # between a label and anything above or below it [in]
_ASIDE = 0.15      # between a label and anything beside it [in]
_RISE = 0.06       # between a label and its own arrow [in]
_HEAD = 0.12       # arrowhead length, kept free of labels [in]
_COLOR = 'tab:blue'


def signal_edges(loop):
    """Who feeds whom: the loop's signal connections by name.

    Parameters
    ----------
    loop : InterconnectedSystem
        A loop whose blocks connect by signal name (as `closed_loop`
        builds them).

    Returns
    -------
    dict
        ``(source, destination) -> [signal names]``; the source is a block
        name or ``'v (input)'`` for the loop's external inputs.
    """
    produced = {_INPUT: list(loop.input_labels)}
    produced.update({b.name: list(b.output_labels) for b in loop.syslist})
    consumed = {b.name: list(b.input_labels) for b in loop.syslist}
    edges = {}
    for source, signals in produced.items():
        for destination, inputs in consumed.items():
            shared = [s for s in signals if s in inputs]
            if shared and source != destination:
                edges[(source, destination)] = shared
    return edges


def _columns(edges, names=()):
    """Column of each block: how many arrows it lies from the input.

    Blocks of `names` that no arrow from the input reaches stand in
    column 0, under the input.
    """
    column, front = {_INPUT: 0}, [_INPUT]
    while front:
        front = [d for (s, d) in edges if s in front and d not in column]
        column.update({d: max(column.values()) + 1 for d in front})
    column.update({name: 0 for name in names if name not in column})
    return column


def _rows(edges, column):
    """Row of each block: the path from the input to the farthest block
    on row 0, the others of each column below it in turn."""
    path = [max(column, key=column.get)]
    while column[path[-1]] > 0:
        path.append(next(s for (s, d) in edges if d == path[-1]
                         and column[s] == column[d] - 1))
    row = dict.fromkeys(path, 0)
    for name, c in column.items():
        if name not in row:
            row[name] = 1 + sum(column[o] == c and o not in path
                                for o in row)
    return row


def _label(signals):
    return (', '.join(signals) if len(signals) <= 4 else
            f'{signals[0]}, ..., {signals[-1]} ({len(signals)})')


def _extent(fig, text, fontsize):
    """Width and height of `text` at `fontsize` [in]."""
    probe = fig.text(0, 0, text, fontsize=fontsize)
    box = probe.get_window_extent()
    probe.remove()
    return box.width / fig.dpi, box.height / fig.dpi


def _ways(edges, column, row):
    """The corridor of each edge (None: it only turns in a channel) and
    the edges of each corridor, in track order from the top."""
    corridors = [[] for _ in range(max(row.values()) + 2)]
    way = {}
    for s, d in edges:
        if column[d] == column[s] + 1:
            way[(s, d)] = None
            continue
        low, high = sorted((row[s], row[d]))
        # Between the two rows; beside one row, below it unless above
        # has fewer tracks.
        choices = (range(low + 1, high + 1) if low < high
                   else (low + 1, low))
        way[(s, d)] = min(choices, key=lambda r: len(corridors[r]))
        corridors[way[(s, d)]].append((s, d))
    for r, tracks in enumerate(corridors):
        # The shortest runs nearest the row they leave: fewer crossings.
        tracks.sort(key=lambda e: abs(column[e[0]] - column[e[1]]),
                    reverse=r == 0)
    return way, corridors


def _ports(edges, way, row):
    """Each edge's port on its source's and its destination's side:
    (index from the top, ports on that side)."""
    start, end = {}, {}
    for name in row:
        for ports, mine, other in ((start, 0, 1), (end, 1, 0)):
            side = [e for e in edges if e[mine] == name]
            side.sort(key=lambda e: row[e[other]] if way[e] is None
                      else way[e] - 0.5)
            ports.update({e: (k, len(side)) for k, e in enumerate(side)})
    return start, end


def _channels(edges, way, column, row, start, end):
    """The edges turning in each channel, in track order from the left.

    Runs to a corridor above their port leave on the nearest tracks from
    the top port down, those below from the bottom port up; runs from a
    corridor into a block mirror them: fewer crossings.
    """
    def height(name, port):
        return -row[name], -port[0]

    def up(e, name):
        return way[e] <= row[name]

    channels = [[] for _ in range(max(column.values()) + 2)]
    for (s, d), r in way.items():
        if r is None:
            channels[column[d]].append((1, 0, (s, d)))
            continue
        e = (s, d)
        rise = height(s, start[e])
        channels[column[s] + 1].append(
            (0, (0, tuple(-h for h in rise)) if up(e, s) else (1, rise), e))
        fall = height(d, end[e])
        channels[column[d]].append(
            (2, (1, fall) if up(e, d) else (0, tuple(-h for h in fall)), e))
    return [[e for *_, e in sorted(tracks, key=lambda t: t[:2])]
            for tracks in channels]


def _layout(fig, edges, column, row, room):
    """Blocks' frames, each edge's route, the labels' sizes, the size of
    the drawing [in]; `room` widens every channel."""
    way, corridors = _ways(edges, column, row)
    start, end = _ports(edges, way, row)
    channels = _channels(edges, way, column, row, start, end)
    size = {name: _extent(fig, name, _BOX_FONT) for name in column}
    labels = {e: (_label(s), *_extent(fig, _label(s), _LABEL_FONT))
              for e, s in edges.items()}
    ports = {n: max(1, *(sum(e[k] == n for e in edges) for k in (0, 1)))
             for n in column}
    box = {n: (size[n][0] + 2 * _PAD,
               max(size[n][1] + 2 * _PAD, ports[n] * _PITCH))
           for n in column}
    ncols, nrows = len(channels) - 1, len(corridors) - 1
    track_x, slot_x, x = {}, [], _GAP
    for j, tracks in enumerate(channels):
        for k, e in enumerate(tracks):
            track_x[(j, e)] = x + _GAP + k * _PITCH
        wide = [labels[e][1] for e in tracks if way[e] is None]
        x += 2 * _GAP + len(tracks) * _PITCH + max(wide, default=0) + room
        if j < ncols:
            width = max(box[n][0] for n in column if column[n] == j)
            slot_x.append(x + width / 2)
            x += width
    width_in, track_y, row_y, y = x, {}, [], 0.0
    for r, tracks in enumerate(corridors):
        for k, e in enumerate(tracks):
            track_y[e] = y - _GAP - (k + 0.5) * _TRACK
        y -= 2 * _GAP + len(tracks) * _TRACK
        if r < nrows:
            height = max(box[n][1] for n in column if row[n] == r)
            row_y.append(y - height / 2)
            y -= height
    frames = {n: (slot_x[column[n]], row_y[row[n]] - y, *box[n])
              for n in column}
    routes = {}
    for e in edges:
        (xs, ys, ws, _), (xd, yd, wd, _) = frames[e[0]], frames[e[1]]
        (k, n), (m, q) = start[e], end[e]
        a = (xs + ws / 2, ys + ((n - 1) / 2 - k) * _PITCH)
        b = (xd - wd / 2, yd + ((q - 1) / 2 - m) * _PITCH)
        if way[e] is None:
            t = track_x[(column[e[1]], e)]
            points = [a, (t, a[1]), (t, b[1]), b]
        else:
            t1, t2 = track_x[(column[e[0]] + 1, e)], track_x[(column[e[1]],
                                                              e)]
            c = track_y[e] - y
            points = [a, (t1, a[1]), (t1, c), (t2, c), (t2, b[1]), b]
        routes[e] = [p for k, p in enumerate(points)
                     if k == 0 or p != points[k - 1]]
    return frames, routes, labels, way, (width_in + _GAP, -y)


def _hits(rect, frames, routes, placed, size):
    """Whether `rect` (x0, y0, x1, y1), with its clearance, touches a
    block, an arrow or a placed label, or leaves the drawing."""
    x0, y0, x1, y1 = rect
    if x0 < 0 or y0 < 0 or x1 > size[0] or y1 > size[1]:
        return True
    near = (x0 - _ASIDE, y0 - _CLEAR, x1 + _ASIDE, y1 + _CLEAR)
    boxes = [(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
             for x, y, w, h in frames.values()]
    for points in routes.values():
        boxes += [(min(p[0], q[0]), min(p[1], q[1]), max(p[0], q[0]),
                   max(p[1], q[1])) for p, q in pairwise(points)]
    return any(a0 <= near[2] and near[0] <= a2 and a1 <= near[3]
               and near[1] <= a3 for a0, a1, a2, a3 in boxes + placed)


def _place(edge, frames, routes, labels, way, placed, size):
    """Where `edge`'s label fits beside one of its horizontal runs."""
    _, w, h = labels[edge]
    points = routes[edge]
    runs = [(p, q) for p, q in pairwise(points) if p[1] == q[1]]
    if way[edge] is not None:               # the corridor's run first
        runs.sort(key=lambda run: -abs(run[1][0] - run[0][0]))
    else:                                   # the run into the block first
        runs.reverse()
    for p, q in runs:
        low, high = sorted((p[0], q[0]))
        high -= _HEAD if q[0] > p[0] else 0
        low += _HEAD if q[0] < p[0] else 0
        # Beside the run's middle (the corridor) or its end (a channel).
        prefer = (low + high) / 2 if way[edge] is not None else high - w / 2
        steps = int(max(high - low - w, 0) / 0.05) + 1
        centres = sorted((low + w / 2 + 0.05 * k for k in range(steps)),
                         key=lambda c: abs(c - prefer))
        for above in (True, False):
            for c in centres:
                y0 = p[1] + _RISE if above else p[1] - _RISE - h
                rect = (c - w / 2, y0, c + w / 2, y0 + h)
                if not _hits(rect, frames, routes, placed, size):
                    return rect
    return None


def _beside(points):
    """Above the middle of the longest horizontal run of `points`: where
    a label goes that found no free place."""
    p, q = max(((p, q) for p, q in pairwise(points)
                if p[1] == q[1]), key=lambda run: abs(run[1][0] - run[0][0]))
    return (p[0] + q[0]) / 2, p[1] + _RISE


def plot_block_diagram(loop, ax=None):
    """Draw a loop's blocks and the named signals between them.

    Blocks stand in columns by their distance (in arrows) from the input
    ``v``; each arrow carries the names of the signals it connects (the
    first and last of a long list), written beside it where no other
    arrow runs (the layout is the module's, `systems.figures.block_diagram`).

    Parameters
    ----------
    loop : InterconnectedSystem
        The loop to draw.
    ax : matplotlib.axes.Axes, optional
        Where to draw; by default a new figure of the diagram's size.
        The diagram is laid out in inches for its fonts: a given `ax`
        should be as large as the default figure, or the labels may no
        longer fit beside their arrows.

    Returns
    -------
    matplotlib.figure.Figure
    """
    edges = signal_edges(loop)
    column = _columns(edges, [b.name for b in loop.syslist])
    row = _rows(edges, column)
    fig = plt.figure() if ax is None else ax.figure
    # Labels of the corridors' long runs first, then the channels'.
    order = sorted(edges, key=lambda e: _ways(edges, column, row)[0][e]
                   is None)
    for tries in range(12):
        frames, routes, labels, way, size = _layout(fig, edges, column, row,
                                                    room=0.3 * tries)
        placed = {}
        for edge in order:
            placed[edge] = _place(edge, frames, routes, labels, way,
                                  list(filter(None, placed.values())), size)
        if all(placed.values()):
            break
    if ax is None:
        title = 0.45
        fig.set_size_inches(size[0], size[1] + title)
        ax = fig.add_axes((0, 0, 1, size[1] / (size[1] + title)))
    for x, y, w, h in frames.values():
        ax.add_patch(FancyBboxPatch(
            (x - w / 2, y - h / 2), w, h, fc='lightyellow', ec='black',
            boxstyle='round,pad=0,rounding_size=0.05'))
    for name, (x, y, _, _) in frames.items():
        ax.text(x, y, name, ha='center', va='center', fontsize=_BOX_FONT)
    for edge in edges:
        xs, ys = zip(*routes[edge], strict=True)
        ax.plot(xs, ys, color=_COLOR, linewidth=1.0)
        ax.annotate('', (xs[-1], ys[-1]), (xs[-1] - _HEAD, ys[-1]),
                    arrowprops=dict(arrowstyle='-|>', color=_COLOR,
                                    shrinkA=0, shrinkB=0, linewidth=1.0))
    for edge, rect in placed.items():
        x, y = ((rect[0] + rect[2]) / 2, rect[1]) if rect else _beside(
            routes[edge])
        ax.text(x, y, labels[edge][0], ha='center', va='bottom',
                fontsize=_LABEL_FONT, color=_COLOR)
    ax.set(xlim=(0, size[0]), ylim=(0, size[1]), aspect='equal',
           title=f"block diagram of '{loop.name}'")
    ax.axis('off')
    return ax.figure
