"""Benchmark: python-control, a hand-fused right-hand side, the fast path.

Run from the repository root::

    python benchmarks/bench_simulate.py            # about 2 minutes
    python benchmarks/bench_simulate.py --quick    # fewer repeats, 16 variants

Scenario: the full adaptive loop (`systems.adaptive_loop()`, motor, PI
current loop and monitor), set-points 1 rad then 2.5 rad for 5 s each
(10 s, 2001 output points), initial estimates at half the true values,
LSODA at rtol 1e-8, atol 1e-10.  Four ways of simulating it run side by
side in this process:

1. ``ct.input_output_response`` on the interconnect (python-control);
2. a hand-fused numpy right-hand side of the same loop, written in this
   file from the paper's equations, solved by `scipy.integrate.solve_ivp`
   (states only: it rebuilds no outputs);
3. the fast path, `systems.fast.compile_loop(loop).simulate`, with its
   broadcast finite-difference Jacobian and with LSODA's own, and
   `systems.simulate` (the public call: checks, divergence guard, fast
   path);
4. a sweep of plant variants (payload, friction, winding resistance):
   `systems.sweep` (chunks integrated together, the batch size chosen by
   measurement), `systems.simulate_batch` with all variants in one
   batch, and the same sweep one variant at a time (``batch_size=1``),
   against one `systems.simulate`; ``--profile`` also splits the batch's
   time between the right-hand side, the Jacobian and LSODA's own work.

Goals of issue 6: `systems.simulate` at most 1.5 times the hand-fused
right-hand side, the sweep of 64 variants at most 6 times one
`systems.simulate`.  Each time is the best of ``--repeat`` runs (the
machine is shared; ratios are taken between runs in this process).
Agreement is the largest difference over all outputs, each divided by
max(1, its largest magnitude).  Sweep metrics (`systems.metrics`) are
compared with those of separate runs, and on a few variants with
python-control.
"""

import argparse
import cProfile
import os
import pstats
import time

import control as ct
import numpy as np
import scipy.integrate

import blocks
import systems
from systems import fast

SETPOINTS, HOLD = (1.0, 2.5), 5.0
SOLVER = 'LSODA'
TOLERANCES = {'rtol': 1e-8, 'atol': 1e-10}

#: State order of `systems.adaptive_loop()`, which the fused version uses.
STATES = ['reference_x1d', 'reference_x2d',
          *(f'kfilters_{s}' for s in blocks.FILTER_SIGNALS),
          *(f'adaptive_law_{s}' for s in blocks.ESTIMATE_SIGNALS),
          'arm_theta', 'arm_omega', 'motor_i', 'current_pi_v03',
          'monitor_dissipated']


def initial_state(loop, estimates):
    """Zero state but the adaptive law's estimates (a1, a2, b0, p)."""
    x0 = np.zeros(loop.nstates)
    for key, signal in zip(('a1', 'a2', 'b0', 'p'), blocks.ESTIMATE_SIGNALS,
                           strict=True):
        x0[loop.state_labels.index(f'adaptive_law_{signal}')] = \
            estimates[key]
    return x0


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


def best_of(repeat, run):
    """Smallest wall time of `repeat` calls of `run`, and its last result."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def disagreement(a, b):
    """Largest |a - b| over rows, each scaled by max(1, max |a|)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(a), axis=1, keepdims=True))
    return float(np.max(np.abs(a - b) / scale))


def metric_disagreement(m1, m2):
    """Largest relative difference between two metric dicts."""
    worst = 0.0
    for key, value in m1.items():
        other = m2[key]
        if np.isfinite(value) or np.isfinite(other):
            worst = max(worst, abs(value - other) / max(1.0, abs(value)))
    return worst


def profile_batch(loop, timepts, v, variants, estimates):
    """Where one batch of all variants spends its time (cProfile).

    cProfile adds a cost per Python call, so the shares of Python code
    (the right-hand side, the Jacobian) are somewhat inflated.
    """
    profiler = cProfile.Profile()
    profiler.enable()
    systems.simulate_batch(loop, timepts, v, variants, estimates=estimates,
                           batch_size=len(variants))
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    total = sum(entry[2] for entry in stats.values())  # all own times

    def own(name):
        return sum(entry[2] for (_, _, func), entry in stats.items()
                   if func == name)

    def inclusive(name, path):
        return sum(entry[3] for (file, _, func), entry in stats.items()
                   if func == name and file.endswith(path))

    # The batch's right-hand side is called through `counted` (which
    # counts the calls) in `_run_group`, its Jacobian through `banded`.
    calls = sum(entry[1] for (file, _, func), entry in stats.items()
                if func == 'counted' and file.endswith('fast.py'))
    parts = {
        "LSODA's own work (Fortran, per step)":
            own("<built-in method scipy.integrate._odepack.lsoda>"),
        'right-hand side (block functions, dispatch)':
            inclusive('counted', 'systems/fast.py'),
        'finite-difference Jacobian (broadcast)':
            inclusive('banded', 'systems/fast.py'),
        'dense output at the time points':
            inclusive('dense_output', 'ivp/base.py'),
        'divergence guard': inclusive('check', 'systems/fast.py'),
        'outputs rebuilt after the integration':
            inclusive('_responses', 'systems/fast.py'),
    }
    print(f"  profile of one batch of {len(variants)} ({total:.2f} s under "
          f"cProfile, about {calls} right-hand-side calls):")
    for label, seconds in parts.items():
        share = 100 * seconds / total
        print(f"    {label:46s}{seconds:6.2f} s {share:5.1f} %")
    rest = total - sum(parts.values())
    print(f"    {'the rest':46s}{rest:6.2f} s {100 * rest / total:5.1f} %")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=3,
                        help='runs per timing, best taken (default 3)')
    parser.add_argument('--variants', type=int, default=64,
                        help='plant variants in the sweep (default 64)')
    parser.add_argument('--quick', action='store_true',
                        help='2 repeats, 16 variants')
    parser.add_argument('--profile', action='store_true',
                        help="split one batch's time (cProfile)")
    args = parser.parse_args()
    if args.quick:
        args.repeat, args.variants = 2, 16
    cores = len(os.sched_getaffinity(0)) if hasattr(
        os, 'sched_getaffinity') else os.cpu_count()
    print(f"cores: {cores} (os.cpu_count() = {os.cpu_count()}); "
          f"numpy {np.__version__}, scipy {scipy.__version__}, "
          f"python-control {ct.__version__}")

    loop = systems.adaptive_loop()
    assert list(loop.state_labels) == STATES, loop.state_labels
    timepts, v = systems.setpoint_steps(SETPOINTS, HOLD)
    estimates = {k: systems.NOMINAL_PLANT[k] / 2 for k in ('a1', 'a2', 'b0')}
    estimates['p'] = 1 / estimates['b0']
    x0 = initial_state(loop, estimates)
    print(f"scenario: adaptive loop, {len(loop.syslist)} blocks, "
          f"{loop.nstates} states; {timepts[-1]:g} s, {timepts.size} points;"
          f" {SOLVER}, rtol {TOLERANCES['rtol']:g}, "
          f"atol {TOLERANCES['atol']:g}")
    options = {'solve_ivp_method': SOLVER, 'solve_ivp_kwargs': TOLERANCES}

    rhs = fused_rhs(loop.params, timepts, v)
    runs = {
        # 1. python-control.
        'ct': lambda: ct.input_output_response(
            loop, timepts, v, x0, t_eval=timepts, **options),
        # 2. The hand-fused right-hand side, states only.
        'fused': lambda: scipy.integrate.solve_ivp(
            rhs, (timepts[0], timepts[-1]), x0, t_eval=timepts,
            method=SOLVER, **TOLERANCES),
        # 3. The fast path (compiling included), with either Jacobian.
        'fast': lambda: fast.compile_loop(loop).simulate(
            timepts, v, x0, **options),
        'fast_lsoda': lambda: fast.compile_loop(loop).simulate(
            timepts, v, x0, vectorized_jacobian=False, **options),
        # 4. The public call (its defaults are these solver options).
        'simulate': lambda: systems.simulate(loop, timepts, v,
                                             estimates=estimates),
    }
    # Interleaved, so that each sees the same load; python-control (slow)
    # at most twice.
    times, results = dict.fromkeys(runs, np.inf), {}
    for repeat in range(args.repeat):
        for name, run in runs.items():
            if name == 'ct' and repeat >= 2:
                continue
            seconds, results[name] = best_of(1, run)
            times[name] = min(times[name], seconds)
    t_ct, t_ref, t_fast, t_fast_lsoda, t_simulate = (
        times[k] for k in ('ct', 'fused', 'fast', 'fast_lsoda', 'simulate'))
    resp_ct, sol_ref, resp_fast, resp_lsoda, resp_simulate = (
        results[k] for k in ('ct', 'fused', 'fast', 'fast_lsoda',
                             'simulate'))
    compiled = fast.compile_loop(loop)
    print(f"compiled: {compiled!r}")

    print()
    print(f"{'single run':46s}{'time [s]':>10s}{'/ fused':>9s}"
          f"{'/ python-control':>18s}")
    for label, seconds in [
            ('python-control input_output_response', t_ct),
            ('hand-fused numpy rhs + solve_ivp (states)', t_ref),
            ('fast simulate (broadcast FD Jacobian)', t_fast),
            ('fast simulate (LSODA FD Jacobian)', t_fast_lsoda),
            ('systems.simulate (checks, guard, fast path)', t_simulate)]:
        print(f"{label:46s}{seconds:10.3f}{seconds / t_ref:9.2f}"
              f"{seconds / t_ct:18.3f}")
    print("agreement with python-control (max |diff| / max(1, |signal|)):")
    print(f"  fast, broadcast Jacobian: outputs "
          f"{disagreement(resp_ct.y, resp_fast.y):.1e}, states "
          f"{disagreement(resp_ct.x, resp_fast.x):.1e}")
    print(f"  fast, LSODA Jacobian:     outputs "
          f"{disagreement(resp_ct.y, resp_lsoda.y):.1e}, states "
          f"{disagreement(resp_ct.x, resp_lsoda.x):.1e}")
    print(f"  systems.simulate:         outputs "
          f"{disagreement(resp_ct.y, resp_simulate.y):.1e}")
    print(f"  hand-fused:               states  "
          f"{disagreement(resp_ct.x, sol_ref.y):.1e}")
    print(f"goal 1: systems.simulate / fused = {t_simulate / t_ref:.2f} "
          f"(at most 1.5), outputs agree to "
          f"{disagreement(resp_ct.y, resp_simulate.y):.1e} (at most 1e-6)")

    # 4. A sweep of plant variants: together (as sweep does by default),
    # all in one batch, and one at a time.
    variants = systems.random_variants(
        args.variants, seed=1, payload=(0.0, 3.0), friction=(0.5, 3.0),
        resistance=(0.8, 1.3))
    loops = {'adaptive': loop}

    def sweep(**kwargs):
        return systems.sweep(loops, variants, timepts, v,
                             estimates=estimates, progress=False, **kwargs)

    sweeps = {'sweep': lambda: sweep(),
              'one batch': lambda: systems.simulate_batch(
                  loop, timepts, v, variants, estimates=estimates,
                  batch_size=len(variants))}
    times, results = dict.fromkeys(sweeps, np.inf), {}
    for _ in range(max(1, args.repeat - 1)):
        for name, run in sweeps.items():
            seconds, results[name] = best_of(1, run)
            times[name] = min(times[name], seconds)
    t_apart, apart = best_of(1, lambda: sweep(batch_size=1))
    records = results['sweep']
    worst_metric = max(metric_disagreement(a['metrics'], b['metrics'])
                       for a, b in zip(apart, records, strict=True))
    worst_batch = max(metric_disagreement(a['metrics'],
                                          systems.metrics(b))
                      for a, b in zip(apart, results['one batch'],
                                      strict=True))
    checked = [0, len(variants) // 2, len(variants) - 1]
    worst_ct = max(metric_disagreement(
        systems.metrics(ct.input_output_response(
            loop, timepts, v, x0, t_eval=timepts, params=dict(variants[k]),
            **options)), records[k]['metrics']) for k in checked)

    print()
    print(f"sweep of {len(variants)} plant variants (payload x0..3, friction "
          f"x0.5..3, resistance x0.8..1.3), against one systems.simulate "
          f"({t_simulate:.3f} s):")
    for label, seconds in [
            ('systems.sweep (default: batched)', times['sweep']),
            ('systems.simulate_batch, one batch', times['one batch']),
            ('systems.sweep, batch_size=1 (apart)', t_apart)]:
        print(f"  {label:38s}{seconds:8.3f} s = "
              f"{seconds / t_simulate:6.2f} x one simulate")
    print(f"  metrics against separate runs: sweep {worst_metric:.1e}, one "
          f"batch {worst_batch:.1e} (largest relative difference)")
    print(f"  sweep against python-control on variants {checked}: metrics "
          f"{worst_ct:.1e}")
    print(f"goal 2: sweep of {len(variants)} / one simulate = "
          f"{times['sweep'] / t_simulate:.2f} (at most 6)")
    if args.profile:
        profile_batch(loop, timepts, v, variants, estimates)

    # 5. Variants that need very different step sizes: one with fast
    # adaptation (gamma_p = Gamma = 50) takes about ten times the steps
    # of the others; the batch must not cost more than running apart.
    mixed = [{'gamma_p': 1.0, 'Gamma': 1.0}] * 6 + [
        {'gamma_p': 50.0, 'Gamma': 50.0}]
    t_mixed, _ = best_of(args.repeat, lambda: compiled.simulate_batch(
        timepts, v, x0, mixed, **options))
    log = compiled.batch_log
    t_mixed_apart, _ = best_of(args.repeat, lambda: [
        compiled.simulate(timepts, v, x0, params=p, **options)
        for p in mixed])
    print()
    print(f"{len(mixed)} variants, one with about 10 times the steps "
          f"(gamma_p = Gamma = 50):")
    print("  batches run: "
          + ', '.join(f"{len(e['variants'])} {e['outcome']} "
                      f"({e.get('elapsed', 0):.2f} s)" for e in log))
    print(f"  simulate_batch {t_mixed:.2f} s, one by one "
          f"{t_mixed_apart:.2f} s: ratio {t_mixed / t_mixed_apart:.2f}")


if __name__ == '__main__':
    main()
