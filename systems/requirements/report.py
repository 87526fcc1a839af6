"""The report of `systems.verify`: margins, pass/fail, worst variants.

A check is one (loop, variant, requirement); it passes where its margin
is ``>= 0`` (the limit itself is met).  A run that diverged has margin
``-inf`` for every requirement and keeps its error.

A report tells the truth or refuses (`systems.requirements.cases`): it
holds at least one loop and one variant, a label that several variants
carry is refused by `VerifyReport.check` (the candidates listed; `verify`
refuses it before any run), and its table shows the value each run used.
`VerifyReport.with_limit` moves a requirement's limit on a finished
report, without a run.
"""

import numbers
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from systems.errors import UnknownNameError
from systems.loops.variations import describe, settings
from systems.requirements.cases import (
    check_columns,
    label,
    run_table,
    value_names,
)

__all__ = ['VerifyReport', 'Check', 'Worst']


class Check(NamedTuple):
    """One loop on one variant against one requirement.

    Attributes
    ----------
    loop, variant, requirement : str
        The loop's name, the variant's label, the requirement's name.
    margin : float
        In the requirement's unit (``-inf`` for a run that diverged).
    unit : str
    error : str or None
        The run's error where it diverged.
    """

    loop: str
    variant: str
    requirement: str
    margin: float
    unit: str
    error: object

    @property
    def passed(self):
        """True where the margin is ``>= 0``."""
        return self.margin >= 0

    def __str__(self):
        verdict = 'passes' if self.passed else 'FAILS'
        why = f' ({self.error})' if self.error else ''
        return (f"{self.loop} on '{self.variant}' {verdict} "
                f"'{self.requirement}': margin {self.margin:.4g} "
                f"{self.unit}{why}")


class Worst(NamedTuple):
    """The variant with the least margin of a loop and a requirement."""

    loop: str
    requirement: str
    index: int
    variant: str
    margin: float
    error: object


def _candidate(variant):
    """What tells a variant apart: its values and the names it overrides.
    """
    overrides = ', '.join(sorted(variant)) or 'nothing'
    return (f'{describe(settings(variant), every=True)}; overrides '
            f'{overrides}')


def _moved(record, old, new, shift):
    """A record whose margin of requirement `old` is moved by `shift` and
    named `new` (a record of a run that diverged has none)."""
    if not record['ok']:
        return record
    metrics = {(new if key == old else key):
               (value + shift if key == old else value)
               for key, value in record['metrics'].items()}
    return {**record, 'metrics': metrics}


@dataclass(frozen=True)
class VerifyReport:
    """Margins of every loop on every variant against every requirement.

    Attributes
    ----------
    loops : tuple of str
    variants : list of dict
        The variants (`Variant` objects keep their factors and labels).
    requirements : tuple of (str, Requirement)
    margins : ndarray
        ``margins[loop, variant, requirement]``, in each requirement's
        unit; ``-inf`` where the run diverged.
    errors : tuple of tuple
        ``errors[loop][variant]``: None, or the run's error.
    resolution : float or None
        The resolution the margins were asked at [s]: at the solver's
        steps on a route that reports them, else the largest spacing of
        the grid they were evaluated on; None: the given time points.
    records : list of dict
        The sweep's records.
    values : tuple of tuple of dict
        ``values[loop][variant]``: each factor and parameter a variant of
        the report sets (`value_names`), with the value the run used: the
        variant's own, else the loop's (NaN where that is not known).

    Raises
    ------
    ValueError
        For no loop or no variant.
    """

    loops: tuple
    variants: list
    requirements: tuple
    margins: np.ndarray
    errors: tuple
    resolution: object
    records: list
    values: tuple

    def __post_init__(self):
        if not (self.loops and self.variants):
            raise ValueError(
                f"a report needs a loop and a variant, got "
                f"{len(self.loops)} loops and {len(self.variants)} variants")

    @classmethod
    def from_records(cls, records, loops, variants, requirements,
                     resolution):
        """The report of `sweep` records whose measure was the margins.

        Parameters
        ----------
        records : list of dict
        loops : dict or sequence of str
            Name to loop (the table reads a loop's own value of a name a
            variant does not set from it), or the names alone (NaN then).
        variants, requirements, resolution
            As the report's attributes.
        """
        margins = np.full((len(loops), len(variants), len(requirements)),
                          -np.inf)
        errors = [[None] * len(variants) for _ in loops]
        row = {name: k for k, name in enumerate(loops)}
        for record in records:
            k, j = row[record['loop']], record['index']
            if record['ok']:
                margins[k, j] = [record['metrics'][name]
                                 for name, _ in requirements]
            else:
                errors[k][j] = record['error']
        return cls(tuple(loops), list(variants), tuple(requirements),
                   margins, tuple(map(tuple, errors)), resolution,
                   list(records), run_table(loops, variants))

    @property
    def labels(self):
        """The variants' labels."""
        return [label(v, j) for j, v in enumerate(self.variants)]

    @property
    def names(self):
        """The requirements' names."""
        return [name for name, _ in self.requirements]

    @property
    def passed(self):
        """True where every check passes."""
        return bool(np.all(self.margins >= 0))

    @staticmethod
    def _index(kind, names, name):
        if name not in names:
            raise UnknownNameError(kind, [name], names)
        return names.index(name)

    def _variant(self, variant):
        """The index of a variant given by index or by label."""
        count = len(self.variants)
        if isinstance(variant, numbers.Integral) and \
                not isinstance(variant, bool):
            if not -count <= variant < count:
                raise IndexError(f"variant index {variant} is out of range:"
                                 f" the report has {count} variants")
            return int(variant) % count
        labels = self.labels
        matches = [j for j, label in enumerate(labels) if label == variant]
        if not matches:
            raise UnknownNameError('variant', [variant], labels)
        if len(matches) > 1:
            which = ', '.join(f'{j} ({_candidate(self.variants[j])})'
                              for j in matches)
            raise ValueError(
                f"variant label {variant!r} is ambiguous: variants {which} "
                f"carry it; give the index of the one meant, e.g. "
                f"check(loop, {matches[0]}, requirement)")
        return matches[0]

    def check(self, loop, variant, requirement):
        """The `Check` of a loop (name), variant (label or index) and
        requirement (name).

        Raises
        ------
        UnknownNameError
            For a name or label the report does not have.
        ValueError
            For a label that several variants carry, listing them.
        IndexError
            For an index out of range.
        """
        k = self._index('loop', list(self.loops), loop)
        j = self._variant(variant)
        r = self._index('requirement', self.names, requirement)
        return Check(self.loops[k], self.labels[j], self.names[r],
                     float(self.margins[k, j, r]),
                     self.requirements[r][1].unit, self.errors[k][j])

    def checks(self):
        """Every `Check`, loops outermost, then variants, requirements."""
        return [self.check(loop, j, name) for loop in self.loops
                for j in range(len(self.variants)) for name in self.names]

    def failures(self):
        """The checks that fail."""
        return [c for c in self.checks() if not c.passed]

    def passes(self):
        """``{(loop, requirement): True where it passes on every variant}``.
        """
        return {(loop, name): bool(np.all(self.margins[k, :, r] >= 0))
                for k, loop in enumerate(self.loops)
                for r, name in enumerate(self.names)}

    def worst(self, loop=None, requirement=None):
        """The `Worst` variant of each loop and requirement (or of one)."""
        out = []
        for k, name_k in enumerate(self.loops):
            for r, name_r in enumerate(self.names):
                if loop not in (None, name_k) or \
                        requirement not in (None, name_r):
                    continue
                j = int(np.argmin(self.margins[k, :, r]))
                out.append(Worst(name_k, name_r, j, self.labels[j],
                                 float(self.margins[k, j, r]),
                                 self.errors[k][j]))
        if loop is not None and requirement is not None:
            if not out:
                self.check(loop, 0, requirement)      # names the culprit
            return out[0]
        return out

    def with_limit(self, requirement, limit, *, name=None):
        """The report with one requirement's limit changed, without a run.

        Where a requirement's margin is its limit less what the signals
        give (`peak`, `below`, `within`, `tracks`, `settles`, `overshoot`,
        `always` and `eventually` of them), or what they give less its
        limit (`above`), a new limit moves the margin of every run by the
        same amount (`Requirement.with_limit`): the report returned is
        the one `systems.verify` returns with the new requirement, to
        rounding.  A run that diverged keeps ``-inf`` and its error; a
        margin of ``+inf`` (nothing required) stays so.

        Parameters
        ----------
        requirement : str
            The requirement's name in the report.
        limit : float
            Its new limit, in its unit.
        name : str, optional
            Its name in the new report; by default the new requirement's
            own (e.g. ``'peak |i| <= 12 A'``).

        Returns
        -------
        VerifyReport
            In the requirement's place the new one under `name`, its
            margins (and the records') moved; the rest as it was.

        Raises
        ------
        UnknownNameError
            For a requirement the report does not have.
        TypeError
            For a requirement whose margin no limit alone moves (`both`,
            `either`, a kind of one's own that does not say), or a name
            that is not a string.
        ValueError
            For a limit that is nan, or a name that another requirement
            of the report or a column of its table has.
        """
        r = self._index('requirement', self.names, requirement)
        old = self.requirements[r][1]
        if old.limit_slope is None:
            raise TypeError(
                f"requirement {requirement!r} ('{old.name}') has no limit "
                "that moves its margin alone (a combination such as "
                "both() or either(), or a kind that does not say): run "
                "systems.verify with the changed requirement")
        new = old.with_limit(limit)
        name = new.name if name is None else name
        if not isinstance(name, str):
            raise TypeError(f"name must be a string, got {name!r:.60}")
        names = [name if k == r else other
                 for k, other in enumerate(self.names)]
        if names.count(name) > 1:
            raise ValueError(f"the report has another requirement named "
                             f"{name!r}: give another name")
        check_columns(names, value_names(self.variants))
        shift = new.limit_slope * (new.limit - old.limit)
        margins = self.margins.copy()
        margins[:, :, r] += shift
        requirements = tuple((names[k], new if k == r else pair[1])
                             for k, pair in enumerate(self.requirements))
        records = [_moved(record, requirement, name, shift)
                   for record in self.records]
        return replace(self, requirements=requirements, margins=margins,
                       records=records)

    def to_dataframe(self):
        """One row per loop and variant (pandas).

        Columns: ``loop``, ``variant`` (the label), each factor and
        parameter a variant sets (`value_names`, sorted) with the value
        the run used (`values`: where a variant does not set a name, the
        loop's own value; NaN where the loop has none), the margin of
        each requirement by its name, ``error``.

        Raises
        ------
        ValueError
            For a requirement or factor named as another column
            (`check_columns`; `verify` refuses it before any run).
        """
        import pandas as pd
        names = value_names(self.variants)
        check_columns(self.names, names)
        rows = []
        for k, loop in enumerate(self.loops):
            for j in range(len(self.variants)):
                used = self.values[k][j]
                rows.append({'loop': loop, 'variant': self.labels[j],
                             **{name: used[name] for name in names},
                             **dict(zip(self.names, self.margins[k, j],
                                        strict=True)),
                             'error': self.errors[k][j]})
        return pd.DataFrame(rows, columns=['loop', 'variant', *names,
                                           *self.names, 'error'])

    def summary(self, failures=10):
        """Markdown: per loop and requirement, passes, worst margin and
        variant; then up to `failures` failing checks."""
        units = [r.unit for _, r in self.requirements]
        total = self.margins.size
        passed = int(np.sum(self.margins >= 0))
        resolution = 'on the given time points' if self.resolution is None \
            else (f"at the solver's steps (CVODE; elsewhere on a "
                  f"{self.resolution * 1e3:g} ms grid)")
        lines = [f"**{passed} of {total} checks pass** ({len(self.loops)} "
                 f"loops x {len(self.variants)} variants x "
                 f"{len(self.names)} requirements; margins "
                 f"{resolution})", '',
                 '| loop | requirement | passes | worst margin '
                 '| worst variant |', '|---|---|---|---|---|']
        for worst in self.worst():
            k, r = self.loops.index(worst.loop), \
                self.names.index(worst.requirement)
            count = int(np.sum(self.margins[k, :, r] >= 0))
            lines.append(
                f"| {worst.loop} | {worst.requirement} | {count}/"
                f"{len(self.variants)} | {worst.margin:.4g} {units[r]} "
                f"| {worst.variant} |")
        failing = self.failures()
        if failing:
            lines += ['', f'Failing checks ({len(failing)}):', '']
            lines += [f'- {check}' for check in failing[:failures]]
            if len(failing) > failures:
                lines.append(f'- ... and {len(failing) - failures} more')
        return '\n'.join(lines)

    def figure(self, requirement=None, x='payload', y='friction', **kw):
        """Heat map of a requirement's margin over two factors, one panel
        per loop, the boundary where the margin changes sign drawn.

        See `systems.figures.margins.margin_heatmap` (the keywords).
        """
        from systems.figures.margins import margin_heatmap
        return margin_heatmap(self, requirement, x, y, **kw)

