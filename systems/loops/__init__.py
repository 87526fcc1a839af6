"""What a loop is: its builders, parameters, variations, scenarios, checks.

Modules, by job:

* `builders`: `closed_loop` for any current-command controller around
  the same plant, `adaptive_loop`, `pid_loop`;
* `wiring`: what a controller may read and must write, checked
  (`MEASURED_SIGNALS`);
* `digital`: a controller made digital, and its `computation_delay`;
* `comparisons`: loops that take the adaptive loop's advantage apart
  (`feedforward_pid_loop`, `comparison_loops`);
* `parameters`: the physical arm, its mapping to ``a1..a5, b0``, gains;
* `variations`: plant variations in physical terms (`Variant`,
  `physical_variant`, `physical_grid`, `random_variants`);
* `scenarios`: set-point sequences (`setpoint_steps`);
* `initial`: a loop's initial state and the law's estimates;
* `checks`: a loop and parameter overrides checked (`check_loop`,
  `validate_params`);
* `signals`: the signals' names, units and meanings, and `signals_of`,
  the one way a response is read.

Nothing here simulates: `systems.simulation` does.
"""

from systems import lazy

__getattr__ = lazy.attributes(__name__)
