"""The report of `systems.verify`: margins, pass/fail, worst variants.

A check is one (loop, variant, requirement); it passes where its margin
is ``>= 0`` (the limit itself is met).  A run that diverged has margin
``-inf`` for every requirement and keeps its error.
"""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from systems.errors import UnknownNameError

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


def _label(variant, index):
    label = getattr(variant, 'label', None)
    return f'variant {index}' if label is None else label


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
        Largest spacing of the grid the margins were evaluated on [s].
    records : list of dict
        The sweep's records.
    """

    loops: tuple
    variants: list
    requirements: tuple
    margins: np.ndarray
    errors: tuple
    resolution: object
    records: list

    @classmethod
    def from_records(cls, records, loops, variants, requirements,
                     resolution):
        """The report of `sweep` records whose measure was the margins."""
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
                   list(records))

    @property
    def labels(self):
        """The variants' labels."""
        return [_label(v, j) for j, v in enumerate(self.variants)]

    @property
    def names(self):
        """The requirements' names."""
        return [name for name, _ in self.requirements]

    @property
    def passed(self):
        """True where every check passes."""
        return bool(np.all(self.margins >= 0))

    def _index(self, kind, names, name):
        if isinstance(name, int) and kind == 'variant':
            return name
        if name not in names:
            raise UnknownNameError(kind, [name], names)
        return names.index(name)

    def check(self, loop, variant, requirement):
        """The `Check` of a loop (name), variant (label or index) and
        requirement (name)."""
        k = self._index('loop', list(self.loops), loop)
        j = self._index('variant', self.labels, variant)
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

    def to_dataframe(self):
        """One row per loop and variant: factors, margins, error (pandas).
        """
        import pandas as pd
        factors = sorted({f for v in self.variants
                          for f in getattr(v, 'factors', {})})
        rows = []
        for k, loop in enumerate(self.loops):
            for j, variant in enumerate(self.variants):
                own = getattr(variant, 'factors', {})
                rows.append({'loop': loop, 'variant': self.labels[j],
                             **{f: own.get(f, 1.0) for f in factors},
                             **dict(zip(self.names, self.margins[k, j],
                                        strict=True)),
                             'error': self.errors[k][j]})
        return pd.DataFrame(rows)

    def summary(self, failures=10):
        """Markdown: per loop and requirement, passes, worst margin and
        variant; then up to `failures` failing checks."""
        units = [r.unit for _, r in self.requirements]
        total = self.margins.size
        passed = int(np.sum(self.margins >= 0))
        resolution = 'the given time points' if self.resolution is None \
            else f'a {self.resolution * 1e3:g} ms grid'
        lines = [f"**{passed} of {total} checks pass** ({len(self.loops)} "
                 f"loops x {len(self.variants)} variants x "
                 f"{len(self.names)} requirements; margins on "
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

