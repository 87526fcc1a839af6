"""The toolbox's own uses of itself, each with its main.

* `paper`: the seed paper's simulation section (its scenario, runs and
  table; ``interlaced`` runs it);
* `variation`: the parameter-variation study, adaptive against PID over
  a plant grid (``python -m systems.studies.variation``);
* `drive_check`: the four comparison loops, or your own
  (``--loop module:function``), against a drive's requirements
  (``python -m systems.verify``, or ``python -m
  systems.studies.drive_check``).
"""

from systems import lazy

__getattr__ = lazy.attributes(__name__)
