"""Many runs: every loop on every variant, one record each, in a store.

Modules, by job:

* `sweep`: `sweep` itself, the checks before the first run;
* `dispatch`: the runs dispatched as tasks and collected as they finish;
* `stops`: how a sweep stops: its verdicts, its runs' errors as they are;
* `tasks`: a task, simulated and measured where it runs;
* `executors`: concurrent.futures, Dask and Ray (`RayExecutor`);
* `fingerprint`: record keys, a hash of everything that computes a run;
* `records`: what a record holds, read back (`load_records`), as a
  table (`to_dataframe`);
* `store`: the SQLite store, nothing half written, none twice;
* `storefile`: a store's file, its format, what a given file is.
"""

from systems import lazy

__getattr__ = lazy.attributes(__name__)
