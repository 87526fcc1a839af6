"""How a sweep stops: its own verdicts, and the errors its runs raise.

`systems.sweeps.dispatch` stops submitting at the first of two kinds of
stop, and raises it once the tasks submitted have given their runs:

* `Halt`, the sweep's own verdict: the executor failed (a killed pool
  worker, a failing submit), the store cannot be written, the measure
  returned a value no store holds.  Raised as `IncompleteSweepError` (or
  `MeasureError`), the error behind it as its ``__cause__``.
* `Raised`, an error a run raised: a simulation's error that is no result
  (not a `SimulationError`: a bug in a block), or the measure's.  Raised
  as itself, its own type and message, whichever executor ran it
  (`systems.sweeps.tasks.portable` sends it back from a worker), with
  what the sweep had done as its ``stopped_sweep`` (`StoppedSweep`) and
  in a note, and the worker's traceback in another.

Either says how many runs finished (all kept) and how to resume.
"""

from typing import NamedTuple

from systems.errors import IncompleteSweepError, StoppedSweep

__all__ = ['Halt', 'Raised']


class Halt(NamedTuple):
    """The sweep's own verdict: `kind` (`IncompleteSweepError` when None)
    saying `cause`, with `error` as its cause and `extra` attributes."""

    cause: str
    error: BaseException
    kind: type
    extra: dict

    def raise_it(self, finished, total, where):
        """Raise the verdict; `finished` are the finished runs' records,
        ``where(held)`` says where they are (`held`: where without a
        store)."""
        error = (self.kind or IncompleteSweepError)(
            f"sweep stopped after {len(finished)} of {total} runs "
            f"finished: {self.cause}; {where()}", len(finished), total,
            finished)
        for name, value in self.extra.items():
            setattr(error, name, value)
        raise error from self.error


class Raised(NamedTuple):
    """An error that the run of `loop`, variant `index` raised, `cause`
    saying how; `traceback` is the one in the executor's worker where it
    was raised (None: it was raised here, its own traceback says where)."""

    cause: str
    error: BaseException
    loop: str
    index: int
    traceback: str

    def raise_it(self, finished, total, where):
        """Raise the run's error as itself (see the module notes)."""
        error, where = self.error, where('its stopped_sweep.records')
        remote = self.traceback
        error.stopped_sweep = StoppedSweep(
            len(finished), total, finished, self.loop, self.index, where,
            remote)
        if hasattr(error, 'add_note'):                # Python 3.11 on
            error.add_note(f"sweep stopped after {len(finished)} of "
                           f"{total} runs finished: {self.cause}; {where}")
            if remote:
                error.add_note("Where it was raised, in the executor's "
                               f"worker:\n{remote.rstrip()}")
        raise error
