"""The requirements of a positioning drive: a 10 A, 24 V drive that tracks.

`drive_requirements` is the suite of the drive check
(`systems.studies.drive_check`) and of notebook 05.
"""

from systems.requirements.kinds import overshoot, peak, settles, tracks

__all__ = ['drive_requirements']


def drive_requirements():
    """The drive check's requirements: a 10 A, 24 V drive that tracks.

    ``|i| <= 10 A``, ``|u| <= 24 V``, ``|theta - yr| <= 0.05 rad`` from
    1.5 s after each move, within 0.02 rad of the set-point 2.5 s after
    each move, overshoot at most 5 %.
    """
    return {'current <= 10 A': peak('i', 10.0),
            'voltage <= 24 V': peak('u', 24.0),
            'tracks to 0.05 rad': tracks(0.05, after=1.5),
            'settles to 0.02 rad': settles(2.5, 0.02),
            'overshoot <= 5 %': overshoot(5.0)}
