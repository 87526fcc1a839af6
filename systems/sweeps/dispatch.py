"""A sweep's runs dispatched as tasks and collected as they finish.

`Dispatch` submits the missing runs as tasks (`systems.sweeps.tasks`), a few at
a time (twice as many as the executor has workers, one at a time in this
process), claims them in the store first (runs another process is
computing are waited for, and taken over if that process is gone), and
writes each run's record as its task completes.  The first run goes
alone, in this process: a measure that raises or returns something a
store cannot hold is found after one run.  Tasks are sized by a fixed
rule, by count (`LEAST_RUNS`), never by a clock: the same sweep forms
the same tasks on any load, so the numpy path's batches (whose results
depend, at the solver's tolerance, on which variants are integrated
together) give the same bits.  Whatever stops the sweep
(a failing executor or submit, the measure, the store, Ctrl-C) stops the
submitting; the tasks already submitted are collected (Ctrl-C cancels
them), and the error says how many runs finished, all of them kept.  An
error that a run raised (a simulation's error that is no result, the
measure's) is raised as itself, its own type and message whichever
executor ran it (`tasks.portable`), the sweep's state in a note and its
``stopped_sweep``; the sweep's own verdicts (an executor that failed, a
store that cannot be written, a value no store holds) are
`IncompleteSweepError` and `MeasureError`.
"""

import concurrent.futures as cf
import importlib.util
import time
import warnings

from systems.errors import IncompleteSweepError, MeasureError
from systems.sweeps.records import make_record, measure_name, storable
from systems.sweeps.stops import Halt, Raised
from systems.sweeps.store import Claim, Result, StoreError
from systems.sweeps.tasks import (
    Crashed,
    Failed,
    Finished,
    MeasureFailed,
    Shipped,
    Task,
    received,
    run_shipped,
    run_task,
)

__all__ = ['Dispatch', 'Memory', 'IncompleteSweepError', 'MeasureError',
           'CHUNK', 'POLL']

#: Most variants in one task (integrated together by `simulate_batch`).
CHUNK = 64

#: Seconds between two looks at runs that another process is computing.
POLL = 0.5

#: Least runs of a task sent to an executor, by simulation path: enough
#: work that the executor's own cost per task (and a fresh pool's fork)
#: is small beside it, with a compiled run some hundred times cheaper
#: than a numpy one and a numpy one some ten times cheaper than
#: python-control's (``python benchmarks/bench_simulate.py`` prints the
#: ratios).  Runs left that would not fill two such tasks run here
#: instead, where no executor is faster.
LEAST_RUNS = {'compiled': CHUNK, 'numpy': 5, 'python-control': 1}


class Memory:
    """The store of a sweep without one: this call's results only."""

    path = None

    def __init__(self):
        self._results = {}

    def claim(self, keys, redo=()):
        return Claim([k for k in keys if k not in self._results],
                     [k for k in keys if k in self._results], [])

    def write(self, results, replace=()):
        self._results.update(results)
        return list(results)

    def results(self, keys):
        return {k: self._results[k] for k in keys if k in self._results}

    def release(self, keys):
        pass

    def close(self):
        pass


def _named(error):
    return f"{type(error).__name__}: {error}"


class Dispatch:
    """A sweep's runs: submitted a few at a time, collected as they end.

    Parameters
    ----------
    plans : list
        The sweep's loops (``name``, ``loop``, ``keys``, ``estimates``,
        ``options``, ``timepts``, ``v``, ``path``; see `systems.sweep`).
    variants, measure, batch_size
        As `sweep` takes them (batch_size checked).
    pool : executors.Pool
    shipped : dict
        Loop name -> ``(digest, payload)`` for workers (`tasks.ship`).
    store : Store or Memory
    study : str or None
        The study's name in the store, for the records.
    progress : bool
    """

    def __init__(self, plans, variants, measure, batch_size, pool, shipped,
                 store, study, progress):
        self.plans, self.variants, self.measure = plans, variants, measure
        self.study = study
        self.batch_size, self.pool, self.shipped = batch_size, pool, shipped
        self.store, self.progress = store, progress
        self.keys = list(dict.fromkeys(k for p in plans for k in p.keys))
        self.results, self.replace = {}, set()
        for key, result in store.results(self.keys).items():
            if isinstance(result, StoreError):
                warnings.warn(f"{result}: that run is computed again",
                              stacklevel=3)
                self.replace.add(key)
            else:
                self.results[key] = result
        self.pending, self.awaiting, self.extra = {}, set(), []
        self.stop, self.failed, self.last_poll, self.bar = None, 0, 0.0, None
        self.total = len(plans) * len(variants)

    def run(self):
        """Every missing run done; `store.Result` by key."""
        self.bar = _progress_bar(len(self.keys), len(self.results),
                                 self.progress)
        try:
            self._loop()
        except KeyboardInterrupt as interrupt:
            for future in self.pending:
                future.cancel()
            if hasattr(interrupt, 'add_note'):        # Python 3.11 on
                interrupt.add_note(self._summary())
            raise
        finally:
            if self.bar is not None:
                self.bar.close()
        if self.stop is not None:
            self.stop.raise_it(self._finished(), self.total, self._where)
        missing = [key for key in self.keys if key not in self.results]
        if missing:                       # never a silent gap
            raise RuntimeError(f"sweep: {len(missing)} runs neither done "
                               "nor stopped (a bug of the sweep)")
        return self.results

    def _tasks(self):
        """Tasks of missing runs ``(plan, [(key, index)], here)``.

        The first run goes alone, here (the probe).  Then, with an
        executor, each worker gets about one task of the runs left (at
        most `CHUNK` runs): the variants of a task are integrated
        together, which costs far less per run than smaller tasks
        (measured on the study grid: two workers with tasks of 5 runs
        slower than one process with tasks of 20).
        """
        seen, todo = set(self.results), []
        for plan in self.plans:
            runs = []
            for index, key in enumerate(plan.keys):
                if key not in seen:
                    seen.add(key)
                    runs.append((key, index))
            if runs:
                todo.append((plan, runs))
        if not todo:
            return
        plan, runs = todo[0]
        yield plan, runs[:1], True
        todo[0] = (plan, runs[1:])
        for plan, runs in todo:
            here, size = self._sizes(plan, len(runs))
            for start in range(0, len(runs), size):
                yield plan, runs[start:start + size], here

    def _sizes(self, plan, left):
        """(here, runs per task) for a loop's `left` runs after the first.

        A given batch size is the task size, on the executor if there is
        one.  Otherwise: `CHUNK` here; with an executor, about one task
        per worker, at least `LEAST_RUNS` of the loop's path each (or
        here, if the runs would not fill two).  Counted, never timed.
        """
        if self.batch_size is not None:
            return self.pool.local, self.batch_size
        least = LEAST_RUNS[plan.path]
        if self.pool.local or left < 2 * least:
            return True, CHUNK
        return False, min(CHUNK, max(-(-left // self.pool.workers), least))

    def _loop(self):
        tasks = self._tasks()
        limit = 1 if self.pool.local else 2 * self.pool.workers
        while True:
            while self.stop is None and len(self.pending) < limit:
                task = self.extra.pop() if self.extra else next(tasks, None)
                if task is None:
                    break
                self._submit(*task)
            if not self.pending:
                if self.stop is not None or not self.awaiting:
                    return
                time.sleep(POLL)
                self._poll()
                continue
            done, _ = cf.wait(list(self.pending),
                              timeout=POLL if self.awaiting else None,
                              return_when=cf.FIRST_COMPLETED)
            for future in done:
                self._collect(future)
            if self.awaiting and self.stop is None:
                self._poll()

    def _submit(self, plan, runs, here):
        claim = self.store.claim([key for key, _ in runs], self.replace)
        self._take_stored(claim.done)
        self.awaiting |= set(claim.held)
        granted = set(claim.granted)
        runs = [(key, index) for key, index in runs if key in granted]
        if not runs:
            return
        task = Task(plan.loop, self.measure,
                    [dict(self.variants[index]) for _, index in runs],
                    plan.timepts, plan.v, plan.estimates, plan.options,
                    self.batch_size)
        remote = not (here or self.pool.local)
        if not remote:
            future = cf.Future()
            future.set_result(run_task(task))
        else:
            digest, payload = self.shipped[plan.name]
            try:
                future = self.pool.executor.submit(run_shipped, Shipped(
                    digest, payload, task._replace(loop=None, measure=None)))
            except Exception as error:
                self._halt(f"the executor refused a task ({_named(error)})",
                           error)
                return
        self.pending[future] = (plan, runs, remote)
        if future.done():
            self._collect(future)

    def _poll(self):
        """Runs another process computes: done, still theirs, or ours now."""
        if time.monotonic() - self.last_poll < POLL:
            return
        self.last_poll = time.monotonic()
        claim = self.store.claim(sorted(self.awaiting), self.replace)
        self.awaiting = set(claim.held)
        self._take_stored(claim.done)
        granted = set(claim.granted)          # their process is gone
        size = self.batch_size or CHUNK
        for plan in self.plans:
            runs = [(key, index) for index, key in enumerate(plan.keys)
                    if key in granted]
            granted -= {key for key, _ in runs}
            self.extra += [(plan, runs[start:start + size], False)
                           for start in range(0, len(runs), size)]

    def _take_stored(self, keys):
        for key, result in self.store.results(keys).items():
            if not isinstance(result, StoreError) and key not in self.results:
                self.results[key] = result
                self._count(result)

    def _collect(self, future):
        plan, runs, remote = self.pending.pop(future)
        if future.cancelled():
            return
        try:
            outcomes = future.result()
        except Exception as error:      # the executor's, not the run's
            self._halt(f"a task failed in the executor ({_named(error)})",
                       error)
            return
        results = {}
        for (key, index), outcome in zip(runs, outcomes, strict=True):
            result = self._result(plan, index, outcome, remote)
            if result is not None:
                results[key] = result
        self._store(results)
        self._release([key for key, _ in runs])

    def _release(self, keys):
        try:
            self.store.release(keys)
        except Exception as error:      # sqlite3.Error: a full disk, say
            self._halt(f"the store could not be written ({_named(error)})",
                       error)

    def _result(self, plan, index, outcome, remote=False):
        """The `Result` to store of one run's outcome, or None where the
        outcome stops the sweep instead (`remote`: it comes from the
        executor's worker)."""
        where = f"loop '{plan.name}', variant {index}"
        name = measure_name(self.measure)
        if isinstance(outcome, MeasureFailed):
            self._raised(Raised(
                f"the measure {name} raised it on {where} (nothing is "
                "stored for that run)", received(outcome.error), plan.name,
                index,
                outcome.traceback if remote else None))
            return None
        if isinstance(outcome, Crashed):
            self._raised(Raised(
                f"the simulation of {where} raised it, which is no "
                "DivergenceError or SimulationError and so no result (a "
                "bug in a block?): nothing is stored for that run",
                received(outcome.error), plan.name, index,
                outcome.traceback if remote else None))
            return None
        if isinstance(outcome, Finished):
            try:
                value = storable(outcome.value, 'its value')
            except TypeError as error:
                self._halt(f"the measure {name} returned a value that a "
                           f"store cannot hold on {where}: {error}", error,
                           MeasureError, measure=name, loop=plan.name,
                           index=index, value=outcome.value)
                return None
            return Result(True, None, value, plan.path, outcome.seconds)
        if isinstance(outcome, Failed):
            return Result(False, outcome.error, None, plan.path,
                          outcome.seconds)
        raise TypeError(f"unknown outcome {outcome!r:.60}")

    def _store(self, results):
        """Store a task's results (key -> `Result`) in one transaction;
        where it cannot be written, none is kept and the sweep stops."""
        if not results:
            return
        try:
            self.store.write(results, self.replace)
        except Exception as error:      # sqlite3.Error: a full disk, say
            self._halt(f"the store could not be written ({_named(error)})",
                       error)
            return
        for key, result in results.items():
            self.results[key] = result
            self._count(result)

    def _count(self, result):
        self.failed += not result.ok
        if self.bar is not None:
            self.bar.update(1)
            if self.failed:
                self.bar.set_postfix(failed=self.failed, refresh=False)

    def _finished(self):
        return [make_record(self.study, p.name, index, self.variants[index],
                            self.results[key])
                for p in self.plans for index, key in enumerate(p.keys)
                if key in self.results]

    def _where(self, held="this error's records"):
        """Where the finished runs are: in the store, else `held`."""
        if self.store.path is None:
            return (f"they are in {held} (give sweep a store to resume "
                    "instead of starting over)")
        return (f"they are stored in '{self.store.path}': calling sweep "
                "again with the same arguments resumes, without redoing them")

    def _summary(self):
        return (f"sweep: {len(self._finished())} of {self.total} runs "
                f"finished; {self._where()}")

    def _halt(self, cause, error, kind=None, **extra):
        """Stop submitting; the first cause is raised at the end, once the
        tasks submitted (a few) have given their runs."""
        if self.stop is None:
            self.stop = Halt(cause, error, kind, extra)

    def _raised(self, raised):
        """`_halt` for an error a run raised (`stops.Raised`)."""
        if self.stop is None:
            self.stop = raised


def _progress_bar(total, initial, enabled):
    """A tqdm bar: a widget where ipywidgets can draw it, text otherwise.

    `tqdm.auto` picks the notebook bar in a notebook, which without
    ipywidgets warns "IProgress not found" and draws nothing useful.
    """
    if not enabled:
        return None
    try:
        widgets = importlib.util.find_spec('ipywidgets') is not None
    except ValueError:                  # a module without a spec
        widgets = False
    if widgets:
        from tqdm.auto import tqdm
    else:
        from tqdm.std import tqdm
    return tqdm(total=total, initial=initial, desc='sweep', unit='run')
