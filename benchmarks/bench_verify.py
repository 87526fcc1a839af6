"""Benchmark: the worst-plant search against random sampling, and speed.

Run from the repository root::

    python benchmarks/bench_verify.py              # a few minutes
    python benchmarks/bench_verify.py --quick      # 3 seeds, 500 runs
    python benchmarks/bench_verify.py --profile    # where the time goes

1. Search against sampling: `systems.worst_case` (differential
   evolution, started from the study's 21-variant grid) and uniform
   random sampling of the same box at the same budget, over ``--seeds``
   seeds: the adaptive loop's peak current on the first pass of the
   study's scenario (0.5, 2.5, -1 rad, 3 s each), payload x0-3,
   friction x0.5-5, resistance x0.7-1.3, limit 16.2 A (which the grid
   meets).  Printed: each seed's least margin found, how often each
   method found a failing plant, and the mean.
2. Speed of a search: ``--evaluations`` runs (2,000 by default) of the
   10 s scenario of `bench_simulate.py` (1 then 2.5 rad, 5 s each, the
   full adaptive loop) on the compiled path; goal 15 s.
3. Speed of `systems.verify`: the four comparison loops x the 21
   variants x the 5 requirements of
   `systems.requirements.drive.drive_requirements` on the study's scenario (21
   s); goal 5 s.

Beside each time, the same runs' `systems.simulate` alone in this
process (the baseline: the ratio is what the search or the report adds),
and where the margins are evaluated: at the solver's steps (the default
on CVODE), on the 0.5 ms grid (the default before, given as time points
with ``resolution=None``) and at the samples only.  The machine is
shared: read the ratios, which are taken in this process.
"""

import argparse
import cProfile
import pstats
import time

import numpy as np
from fused import HOLD, SETPOINTS

import systems
from systems.requirements import peak, tracks
from systems.requirements.drive import drive_requirements
from systems.requirements.verification import RESOLUTION, refine
from systems.studies.variation import REPEATED_HOLD, REPEATED_MOVES, study_grid

GOALS = {'search of 2,000 runs [s]': 15.0, 'verify 21 x 4 x 5 [s]': 5.0}

BOX = {'payload': (0, 3), 'friction': (0.5, 5), 'resistance': (0.7, 1.3)}


def timed(run):
    start = time.perf_counter()
    value = run()
    return time.perf_counter() - start, value


def search_against_sampling(seeds, budget):
    """Least margin found by each method, seed by seed."""
    loop = systems.adaptive_loop(monitor=False)
    timepts, v = systems.setpoint_steps(REPEATED_MOVES[:3], REPEATED_HOLD)
    requirement = peak('i', 16.2)
    grid = systems.verify({'adaptive': loop}, study_grid(), timepts, v,
                          [requirement])
    print(f"\n1. worst plant, budget {budget}: the grid's least margin "
          f"{grid.margins.min():.4f} A ({grid.worst()[0].variant})")
    print('| seed | search [A] | random [A] | search found |')
    print('|---|---|---|---|')
    found = {m: [] for m in ('differential_evolution', 'random')}
    for seed in range(seeds):
        for method in found:
            result = systems.worst_case(
                loop, requirement, BOX, timepts, v, budget=budget,
                seed=seed, grid=study_grid(), method=method)
            found[method].append(result)
        de, rnd = found['differential_evolution'][-1], found['random'][-1]
        print(f"| {seed} | {de.margin:.4f} | {rnd.margin:.4f} | "
              f"{de.variant.label} |")
    for method, results in found.items():
        margins = np.array([r.margin for r in results])
        print(f"{method}: failing plant found in "
              f"{int(np.sum(margins < 0))}/{seeds} seeds, mean least margin "
              f"{margins.mean():.4f} A, median {np.median(margins):.4f} A")
    wins = sum(a.margin < b.margin for a, b in zip(
        *found.values(), strict=True))
    print(f"search below sampling in {wins}/{seeds} seeds")


def _steps(timepts, v):
    return (timepts, v), {'resolution': RESOLUTION}, \
        {'resolve_extremes': RESOLUTION}


def _grid(timepts, v):
    return refine(timepts, v, RESOLUTION), {'resolution': None}, {}


def _samples(timepts, v):
    return (timepts, v), {'resolution': None}, {}


#: Where the margins are evaluated: the default (the solver's steps on
#: CVODE, issue 28), the 0.5 ms grid the default was before, the samples.
WAYS = {"solver's steps": _steps, '0.5 ms grid': _grid,
        'samples only': _samples}


def search_speed(evaluations, way):
    """Time of a search of `evaluations` runs of the 10 s scenario."""
    loop = systems.adaptive_loop()
    grid, search, simulate = way(*systems.setpoint_steps(SETPOINTS, HOLD))
    requirement = tracks(0.05, after=1.5)
    systems.simulate(loop, *grid, **simulate)                # warm
    single = min(timed(lambda: systems.simulate(loop, *grid, **simulate))[0]
                 for _ in range(5))
    seconds, result = timed(lambda: systems.worst_case(
        loop, requirement, BOX, *grid, budget=evaluations, seed=0,
        **search))
    return seconds, result.evaluations, single


def verify_speed(way):
    loops = systems.comparison_loops()
    grid, search, simulate = way(*systems.setpoint_steps(REPEATED_MOVES,
                                                         REPEATED_HOLD))
    variants = study_grid()
    systems.verify(loops, variants[:1], *grid, drive_requirements(),
                   **search)                                 # warm
    alone, _ = timed(lambda: [systems.simulate(loop, *grid,
                                               params=dict(variant),
                                               **simulate)
                              for loop in loops.values()
                              for variant in variants])
    seconds, _ = timed(lambda: systems.verify(
        loops, variants, *grid, drive_requirements(), **search))
    return seconds, alone


def profile(run, lines=15):
    profiler = cProfile.Profile()
    profiler.runcall(run)
    stats = pstats.Stats(profiler).sort_stats('tottime')
    stats.print_stats(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true')
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--budget', type=int, default=100)
    parser.add_argument('--evaluations', type=int, default=2000)
    parser.add_argument('--profile', action='store_true',
                        help='profile the verify and a search of 200 runs')
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.evaluations = 3, 500
    if args.profile:
        timepts, v = systems.setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
        profile(lambda: systems.verify(systems.comparison_loops(),
                                       study_grid(), timepts, v,
                                       drive_requirements()))
        profile(lambda: search_speed(200, _steps))
        return
    search_against_sampling(args.seeds, args.budget)
    print('\n2-3. speed (compiled path; shared machine: ratios)')
    print('| what | margins at | time [s] | runs | simulate alone [s] '
          '| ratio | goal [s] |')
    print('|---|---|---|---|---|---|---|')
    searches = {}
    for name, way in WAYS.items():
        seconds, runs, single = searches[name] = search_speed(
            args.evaluations, way)
        print(f"| search | {name} | {seconds:.2f} | {runs} | "
              f"{runs * single:.2f} | {seconds / (runs * single):.2f} | "
              f"{GOALS['search of 2,000 runs [s]'] * runs / 2000:g} |")
    for name, way in WAYS.items():
        seconds, alone = verify_speed(way)
        print(f"| verify 21 x 4 x 5 | {name} | {seconds:.2f} "
              f"| 84 | {alone:.2f} | {seconds / alone:.2f} | "
              f"{GOALS['verify 21 x 4 x 5 [s]']:g} |")
    steps, grid = searches["solver's steps"][0], searches['0.5 ms grid'][0]
    print(f"\nthe search at the solver's steps takes {steps / grid:.2f} of "
          "its time on the 0.5 ms grid (same process)")


if __name__ == '__main__':
    main()
