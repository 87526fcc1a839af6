"""Angle sensor: band-limited measurement noise and encoder quantization."""

import numpy as np

from .checks import check_nonnegative, check_positive
from .protocol import Block

__all__ = ['angle_sensor']

_RULES = {'noise_std': check_nonnegative, 'quantization': check_nonnegative}


def _check_seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(f"parameter 'seed' must be an integer, got {seed!r}")
    if seed < 0:
        raise ValueError(f"parameter 'seed' must be nonnegative, got {seed!r}")
    return int(seed)


def _noise_shape(bandwidth, duration, seed):
    """Angular frequencies, amplitudes and phases of unit-variance noise.

    Seeded Gaussian white noise, band-limited by keeping only its Fourier
    components ``k/duration`` for ``0 < k/duration <= bandwidth``.  The
    amplitudes are scaled so that the mean square over one period is 1
    exactly: a sum of ``n`` cosines of amplitude ``A_k`` has mean square
    ``sum(A_k^2)/2``.  There is no constant term, so the mean is zero.
    """
    count = int(np.floor(bandwidth * duration + 1e-9))
    if count < 1:
        raise ValueError(
            f"parameter 'duration' ({duration}) must be at least "
            f"1/bandwidth ({1 / bandwidth:g} s) to hold one noise period")
    rng = np.random.default_rng(seed)
    coefficients = rng.standard_normal(count) \
        + 1j * rng.standard_normal(count)
    amplitudes = np.abs(coefficients)
    amplitudes *= np.sqrt(2 / np.sum(amplitudes**2))
    frequencies = 2 * np.pi * np.arange(1, count + 1) / duration
    return frequencies, amplitudes, np.angle(coefficients)


def _quantized(value, step):
    # Round to the nearest multiple of the resolution (step 0: exact).
    return step * np.round(value / step) if step > 0 else value


def angle_sensor(noise_std=0.0, bandwidth=20.0, quantization=0.0, seed=0,
                 duration=60.0, *, name='angle_sensor'):
    """Angle measurement with band-limited noise and quantization.

    ``theta_meas = Q(theta + noise_std*w(t))`` where ``w`` is a seeded,
    zero-mean, unit-variance noise band-limited to `bandwidth` and ``Q``
    rounds to the nearest multiple of `quantization` (an encoder's
    resolution, e.g. ``2*pi/4096`` rad).  Insert it between arm and
    controller with ``systems.adaptive_loop(sensor=...)``,
    ``systems.pid_loop(sensor=...)`` or ``systems.closed_loop(sensor=...)``.

    The noise is a deterministic, smooth function of time: a sum of
    cosines at the frequencies ``k/duration`` [Hz] up to `bandwidth`, with
    the seeded Fourier coefficients of white Gaussian noise.  The solver
    may evaluate it at any time and in any order and always gets the same
    value, and its step size is limited only by the band, not by sample
    edges.  The noise repeats with period `duration` (make it at least as
    long as the simulation); its standard deviation over one period is
    exactly `noise_std`.  Evaluating it costs ``bandwidth*duration``
    cosines per call.

    Quantization makes the output, hence the loop's right-hand side,
    discontinuous in ``theta``: each step of the count forces the
    adaptive solver to shrink its steps to locate the edge, which costs
    solver time.

    Parameters
    ----------
    noise_std : float, optional
        Standard deviation of the noise [rad], >= 0.  A python-control
        parameter of the block, so it can be overridden at simulation
        time (``params={'noise_std': ...}``); the noise's shape stays the
        one fixed at construction.
    bandwidth : float, optional
        Highest frequency of the noise [Hz], > 0.  Fixed at construction.
        The default, 20 Hz, is about 25 times the reference model's
        bandwidth (4 rad/s) and well below the current loop's (about
        160 Hz).
    quantization : float, optional
        Resolution of the measurement [rad], >= 0; 0 (the default) for an
        exact reading.  A python-control parameter, like `noise_std`.
    seed : int, optional
        Seed of the noise, >= 0: the same seed gives the same noise.
        Fixed at construction.
    duration : float, optional
        Period of the noise [s], > 0, at least ``1/bandwidth``.  Fixed at
        construction.
    name : str, optional
        System name.

    Returns
    -------
    Block
        Static block: input ``theta`` [rad]; output ``theta_meas`` [rad];
        parameters ``noise_std`` and ``quantization``.

    Raises
    ------
    TypeError
        For a parameter that is not a real number (`seed`: an integer).
    ValueError
        For a negative `noise_std`, `quantization` or `seed`, a
        non-positive `bandwidth` or `duration`, or a `duration` shorter
        than ``1/bandwidth``.  The same rules apply to overrides of
        `noise_std` and `quantization` given to ``systems.simulate``.
    """
    bandwidth = check_positive('bandwidth', bandwidth)
    duration = check_positive('duration', duration)
    seed = _check_seed(seed)
    frequencies, amplitudes, phases = _noise_shape(bandwidth, duration, seed)

    def output(t, x, u, params):
        noise_std, step = params['noise_std'], params['quantization']
        theta = u[0]
        if noise_std > 0:
            # outer(t, f) broadcasts over an array of times too.
            theta = theta + noise_std * (
                np.cos(np.multiply.outer(t, frequencies) + phases)
                @ amplitudes)
        return [_quantized(theta, step)]

    # The noise lives in a closure over its shape, so there is no kernel
    # (loops with this block run on the numpy fast path); its shape's
    # arguments are declared as what, besides params, makes the block.
    return Block(
        None, None, output, inputs=['theta'], outputs=['theta_meas'],
        params={'noise_std': noise_std, 'quantization': quantization},
        name=name, rules=_RULES, feedthrough=True, vectorized=True,
        construction={'bandwidth': bandwidth, 'seed': seed,
                      'duration': duration})
