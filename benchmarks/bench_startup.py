"""Start-up: what ``import systems`` and the ``interlaced`` command cost.

Each case is a fresh Python process (``subprocess``), timed from start to
exit, best of `--repeat` runs, interleaved; printed in seconds beside the
bare interpreter (``python -c pass``) in the same run.  Goals (issue "the
engine in rooms"): ``interlaced --help``, ``--version`` and a malformed
option answer in under 0.3 s (the arguments are read before the engine
is imported); ``import systems`` costs at most 0.2 s more than ``import
control`` (the face is lazy: a name's room is imported when the name is
first read, numba, SUNDIALS, dask and pandas when first used).

    python benchmarks/bench_startup.py [--repeat 7]
"""

import argparse
import shutil
import subprocess
import sys
import time

PYTHON = sys.executable

CASES = {
    'python -c pass': [PYTHON, '-c', 'pass'],
    'import control': [PYTHON, '-c', 'import control'],
    'import systems': [PYTHON, '-c', 'import systems'],
    'import systems; systems.simulate': [
        PYTHON, '-c', 'import systems; systems.simulate'],
    'interlaced --help': ['interlaced', '--help'],
    'interlaced --version': ['interlaced', '--version'],
    'interlaced --format jpg (unknown format)': [
        'interlaced', '--format', 'jpg'],
    'interlaced --hold x (not a number)': ['interlaced', '--hold', 'x'],
    'interlaced --colour (unknown option)': ['interlaced', '--colour'],
}

#: The goals [s]: a case's time, or its time beyond another case's.
GOALS = {
    'interlaced --help': 0.3, 'interlaced --version': 0.3,
    'interlaced --format jpg (unknown format)': 0.3,
    'interlaced --hold x (not a number)': 0.3,
    'interlaced --colour (unknown option)': 0.3,
}
BEYOND = {'import systems': ('import control', 0.2),
          'import systems; systems.simulate': ('import control', 0.2)}


def _seconds(command):
    start = time.perf_counter()
    subprocess.run(command, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=7)
    args = parser.parse_args(argv)
    if shutil.which('interlaced') is None:
        sys.exit("the interlaced command is not installed: pip install -e .")
    best = {name: float('inf') for name in CASES}
    for _ in range(args.repeat):
        for name, command in CASES.items():
            best[name] = min(best[name], _seconds(command))
    bare = best['python -c pass']
    print(f"{'case':44s} {'best [s]':>9s} {'/ bare':>7s}  goal")
    for name, seconds in best.items():
        goal = ''
        if name in GOALS:
            met = 'met' if seconds < GOALS[name] else 'NOT met'
            goal = f"< {GOALS[name]:g} s: {met}"
        elif name in BEYOND:
            other, most = BEYOND[name]
            extra = seconds - best[other]
            met = 'met' if extra <= most else 'NOT met'
            goal = f"{extra:+.3f} s beyond {other} (<= {most:g}): {met}"
        print(f"{name:44s} {seconds:9.3f} {seconds / bare:7.1f}  {goal}")


if __name__ == '__main__':
    main()
