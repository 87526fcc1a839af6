"""What a response or a loop tells: metrics, linear tools, estimates.

Modules, by job:

* `metrics`: tracking and effort metrics of a response, per set-point
  move, and the Lyapunov identity's residual;
* `linear`: python-control's linear tools on the loops (`rest_point`,
  `linearize_loop`, `loop_gain`);
* `estimates`: how the adaptive law's estimates travel, in numbers and
  in words.
"""

from systems import lazy

__getattr__ = lazy.attributes(__name__)
