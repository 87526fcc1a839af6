"""The benchmarks' yardstick: the adaptive loop as one hand-fused function.

`fused_rhs` is the whole adaptive loop (reference model, filters, law,
arm, motor, PI loop, monitor) written by hand as one numpy right-hand
side, each quantity computed once: the best pure-Python code a user would
write, against which every path of the toolbox is timed.  It is the one
exemption from "each equation written once" (it is the yardstick, kept
in step by the benchmark's agreement check), and the benchmark's
scenario is defined here with it.
"""

import numpy as np

import blocks

SETPOINTS, HOLD = (1.0, 2.5), 5.0
SOLVER = 'LSODA'
TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}

#: State order of `systems.adaptive_loop()`, which the fused version uses.
STATES = ['reference_x1d', 'reference_x2d',
          *(f'kfilters_{s}' for s in blocks.FILTER_SIGNALS),
          *(f'adaptive_law_{s}' for s in blocks.ESTIMATE_SIGNALS),
          'arm_theta', 'arm_omega', 'motor_i', 'current_pi_v03',
          'monitor_dissipated']


def fused_rhs(p, timepts, v):
    """The whole adaptive loop as one numpy function, written by hand.

    The same equations as the blocks (eqs. (11), (13)-(17), the motor and
    the monitor's dissipation rate), each quantity computed once; the
    constant gain matrices are computed once outside.  Inputs are
    interpolated as python-control does.
    """
    a1, a2, b0, a3, a4, a5 = (p[k] for k in ('a1', 'a2', 'b0', 'a3', 'a4',
                                            'a5'))
    c1, c2, k1, k2, d1 = (p[k] for k in ('c1', 'c2', 'k1', 'k2', 'd1'))
    gamma_p, sign_b0 = p['gamma_p'], p['sign_b0']
    lam1, lam2, kp, Ti, u_max = (p[k] for k in ('lam1', 'lam2', 'kp', 'Ti',
                                               'u_max'))
    Gamma = np.asarray(p['Gamma'], dtype=float) * np.eye(3) \
        if np.ndim(p['Gamma']) == 0 else np.asarray(p['Gamma'], dtype=float)
    n_dir = d1 * np.linalg.solve(blocks.observer_p0(k1, k2), [0.0, 1.0])
    T, V = np.asarray(timepts, dtype=float), np.asarray(v, dtype=float)

    def f(t, x):
        idx = min(max(int(np.searchsorted(T, t)), 1), len(T) - 1)
        dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
        vt = V[idx - 1] * (1 - dt) + V[idx] * dt
        (x1d, x2d, xi01, xi02, xi11, xi12, xi21, xi22, v01, v02,
         a1h, a2h, b0h, ph, y, omega, i, v03, _) = x
        # Reference model, eq. (16).
        yr_ddot = -lam2 * x2d - lam1 * x1d + lam1 * vt
        # Adaptive law, eqs. (13)-(14).
        z1 = y - x1d
        Psi = c1 * z1 + xi02 - x2d + a1h * (xi12 - y) + a2h * xi22
        z2 = v02 + ph * Psi
        g = ph * (c1 - a1h)
        omega_bar = np.array([-g * (xi12 - y), -g * xi22, -g * v02 - z1])
        tau1 = np.array([(xi12 - y) * z1, xi22 * z1, 0.0])
        thd = Gamma @ (tau1 - omega_bar * z2)
        n = n_dir * (z1 + g * z2)
        beta2 = (ph * (c1 * (xi02 - x2d) + k2 * (y - xi01)
                       - a1h * (xi02 + k2 * xi11)
                       - a2h * (k2 * xi21 + np.sin(y)) - yr_ddot)
                 + gamma_p * sign_b0 * Psi**2 * z1 - k2 * v01)
        uc = (-c2 * z2 - beta2 + omega_bar @ np.array([a1h, a2h, b0h])
              - ph * ((xi12 - y) * thd[0] + xi22 * thd[1] + n[1]))
        # PI current loop with anti-windup, eq. (17).
        error = uc - i
        voltage = kp * error + v03
        u = min(max(voltage, -u_max), u_max)
        # Monitor: observer error, eq. (2), and V2's decrease rate.
        eps1 = y - (xi01 + a1 * xi11 + a2 * xi21 + b0 * v01)
        eps2 = omega + a1 * y - (xi02 + a1 * xi12 + a2 * xi22 + b0 * v02)
        return np.array([
            x2d, yr_ddot,
            -k1 * xi01 + xi02 + k1 * y + n[0], -k2 * xi01 + k2 * y + n[1],
            -k1 * xi11 + xi12 - y, -k2 * xi11,
            -k1 * xi21 + xi22, -k2 * xi21 - np.sin(y),
            -k1 * v01 + v02, -k2 * v01 + uc,
            thd[0], thd[1], thd[2], gamma_p * sign_b0 * z1 * Psi,
            omega, b0 * i - a1 * omega - a2 * np.sin(y),     # eq. (11)
            -a3 * omega - a4 * i + a5 * u,                    # motor
            (kp * error + u - voltage) / Ti,
            c1 * z1**2 + c2 * z2**2 + (eps1**2 + eps2**2) / d1])

    return f
