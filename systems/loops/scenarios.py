"""Set-point sequences for the simulations (`setpoint_steps`) and the
paper's scenario."""

__all__ = ['setpoint_steps', 'PAPER_SETPOINTS', 'PAPER_HOLD',
           'ESTIMATE_CHOICES']

#: Set-points of the paper-style scenario [rad]: moves of different size
#: and sign, one past horizontal (pi/2), where gravity changes sign.
PAPER_SETPOINTS = (1.0, 2.5, -1.0, 0.0)

#: Time spent at each set-point [s].
PAPER_HOLD = 4.0

#: Where the paper's scenario starts the adaptive law's estimates: at half
#: the true values ('half', the paper's) or at them ('nominal').
ESTIMATE_CHOICES = ('half', 'nominal')


def setpoint_steps(levels, hold, dt=0.005):
    """Time grid and a set-point that steps from level to level.

    The set-point is a `systems.loops.steps.Steps`: `systems.simulate`
    steps it exactly at ``k * hold`` (the value at a step's instant is
    the new level), whatever the grid's spacing.  Read as an array (what
    python-control's ``input_output_response`` reads) it is its samples
    on the grid, which python-control interpolates linearly: each step a
    ramp one spacing `dt` long, ending at the step's instant.

    Parameters
    ----------
    levels : sequence of float
        Set-points [rad], each held for `hold` seconds from t = 0 on.
    hold : float
        Duration of each set-point [s], a multiple of `dt`.
    dt : float, optional
        Grid spacing [s].

    Returns
    -------
    timepts : ndarray
        ``len(levels)*hold/dt + 1`` uniform time points.
    v : Steps
        The set-point, ``levels[k]`` from ``k * hold`` on, its grid
        `timepts`.
    """
    # numpy and blocks (python-control) are loaded when a scenario is
    # made, not when its constants are read (the command line's --help).
    import numpy as np

    from blocks.checks import check_positive
    from systems.loops.steps import Steps
    levels = np.asarray(levels, dtype=float)
    if levels.ndim != 1 or levels.size == 0 or not np.all(
            np.isfinite(levels)):
        raise ValueError("levels must be a non-empty 1-D sequence of finite "
                         "set-points")
    hold, dt = check_positive('hold', hold), check_positive('dt', dt)
    per_level = round(hold / dt)
    if per_level < 1 or not np.isclose(per_level * dt, hold):
        raise ValueError(f"hold ({hold}) must be a positive multiple of "
                         f"dt ({dt})")
    timepts = np.arange(levels.size * per_level + 1) * dt
    starts = timepts[np.arange(levels.size) * per_level]  # grid points
    return timepts, Steps(starts, levels, grid=timepts)
