"""The drive check: the toolbox's four loops against a drive's requirements.

``python -m systems.studies.drive_check`` prints the report of the
comparison loops (`systems.comparison_loops`) over the variation study's
plant grid (`systems.studies.variation.study_grid`) against the
requirements of a 10 A, 24 V positioning drive
(`systems.requirements.drive.drive_requirements`).
"""

import argparse

from systems.loops.comparisons import comparison_loops
from systems.loops.scenarios import setpoint_steps
from systems.requirements.drive import drive_requirements
from systems.requirements.verification import RESOLUTION, verify
from systems.studies.variation import REPEATED_HOLD, REPEATED_MOVES, study_grid

__all__ = ['main']


def main(argv=None):
    """Print the report of the comparison loops over the study's grid."""
    parser = argparse.ArgumentParser(
        prog='python -m systems.studies.drive_check',
        description="The toolbox's four comparison loops over the plant "
                    "grid of systems.studies.variation, against a drive's "
                    "requirements (systems.requirements.drive."
                    "drive_requirements).")
    parser.add_argument('--store', default=None,
                        help='a sweep store (SQLite file) to keep the runs')
    parser.add_argument('--resolution', type=float, default=RESOLUTION * 1e3,
                        help='largest spacing of the output grid the '
                             'margins are evaluated on [ms] (default: '
                             '%(default)g; 0: the 5 ms samples only)')
    parser.add_argument('--figure', default=None,
                        help='write the heat map of the voltage margin '
                             'over payload and friction to this file')
    args = parser.parse_args(argv)
    if args.resolution < 0:
        parser.error(f"--resolution must be 0 or more, got {args.resolution}")
    timepts, v = setpoint_steps(REPEATED_MOVES, REPEATED_HOLD)
    report = verify(comparison_loops(), study_grid(), timepts, v,
                    drive_requirements(), store=args.store,
                    resolution=args.resolution * 1e-3 or None)
    print(report.summary())
    if args.figure:
        report.figure('voltage <= 24 V').savefig(args.figure)
    return report


if __name__ == '__main__':
    main()
