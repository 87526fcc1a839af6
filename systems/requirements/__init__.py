"""Signed margins: requirements, the drive's suite, verify, the worst plant.

A requirement's margin is its robustness in the sense of signal temporal
logic, in its own physical unit: positive where it is met with that much
to spare, negative where it is violated by that much.  This package's
face is the vocabulary a suite is written in: the drive's kinds (`peak`,
`tracks`, `settles`, `overshoot`) and the formulas to compose one's own
(`below`, `above`, `within`, `always`, `eventually`, `both`, `either`).

Modules, by job:

* `stl`: signal temporal logic on responses (predicates, windows, min
  and max), the `Requirement` base;
* `kinds`: the requirements of a positioning drive, one class per kind,
  and `Margins`, the measure of a sweep;
* `extremes`: the peaks of a response between its solver's steps;
* `drive`: the suite of a 10 A, 24 V drive (`drive_requirements`);
* `verification`: `verify` (a sweep whose measure is the margins) and
  where it evaluates them (`margin_grid`);
* `cases`: what a report refuses (no variant, a label twice, a
  requirement named as a column) and the values its table shows;
* `report`: `VerifyReport`, what `verify` returns;
* `box`: the box of a search, its variants (`box_variant`) and the grid
  in it, as given;
* `worst_plant`: `worst_case`, the worst plant in a box of factors.
"""

from systems import lazy
from systems.requirements.kinds import (
    Margins,
    Move,
    MoveRequirement,
    Named,
    Peak,
    moves,
    overshoot,
    peak,
    settles,
    tracks,
)
from systems.requirements.stl import (
    EDGE_TOLERANCE,
    Requirement,
    above,
    always,
    below,
    both,
    either,
    eventually,
    within,
)

__all__ = ['Requirement', 'Margins', 'below', 'above', 'within', 'always',
           'eventually', 'both', 'either', 'peak', 'tracks', 'settles',
           'overshoot', 'moves', 'Move', 'MoveRequirement', 'Named', 'Peak',
           'EDGE_TOLERANCE']

__getattr__ = lazy.attributes(__name__)
