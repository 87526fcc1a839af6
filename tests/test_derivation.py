"""docs/derivation.md checked: the identity symbolically, the code numerically.

The page derives the adaptive law for the arm and claims that, with an
ideal current, ``dV2/dt + c1 z1^2 + c2 z2^2 + |eps|^2/d1 = 0`` holds
identically.  Here the plant, the filters, the reference model and the
law are written as the page writes them (`page`) and the claim is checked
as an identity of polynomials in every state, estimate, set-point, plant
parameter and gain, for a general symmetric Gamma and either sign of b0.
The arithmetic is sympy's sparse polynomial ring (every product expanded
as it is formed, no ``simplify``); ``sin y`` is a symbol of its own, so
the identity holds whatever the nonlinearity's value; the reciprocals the
page divides by (``1/d1``, ``1/gamma_p``, ``1/|b0|``, ``1/k1``, ``1/k2``,
``1/det Gamma``, ``1/det P0``) are symbols too, cleared at the end by
multiplying with what they are the reciprocal of (`numerator`).

The check has teeth: undoing any one of the page's corrections 1-4, or
taking a Gamma that is not symmetric (clarification A), leaves a residual.
And the code's kernels (`blocks.adaptive_law`, `blocks.kfilters`,
`blocks.arm`, `blocks.reference_model`, `blocks.lyapunov_monitor`) give
the page's formulas at random points, to rounding.
``tests/test_lyapunov.py`` checks the same identity numerically, along
simulations of the loop.
"""

import math
import re
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from sympy.polys.domains import ZZ
from sympy.polys.rings import ring

from blocks.adaptive_law import LAW_KERNEL
from blocks.arm import ARM_KERNEL
from blocks.kfilters import KFILTERS_KERNEL
from blocks.monitor import MONITOR_KERNEL
from blocks.reference_model import REFERENCE_KERNEL
from systems.loops.parameters import NOMINAL_GAINS, NOMINAL_PLANT

ROOT = Path(__file__).parents[1]
PAGE = ROOT / 'docs' / 'derivation.md'

#: The closed loop's states with an ideal current: arm (y = eta1, eta2),
#: filters (15), estimates (14) and reference model (16).
STATES = ('y', 'eta2', 'xi01', 'xi02', 'xi11', 'xi12', 'xi21', 'xi22',
          'v01', 'v02', 'a1h', 'a2h', 'b0h', 'ph', 'x1d', 'x2d')
#: What else the formulas read: set-point, plant (``B = |b0|``), gains,
#: Gamma's nine entries, ``sy = sin y`` and the armature current ``i``
#: (the real loop's), then the reciprocals, each a symbol.
OTHERS = ('v', 'a1', 'a2', 'B', 'c1', 'c2', 'k1', 'k2', 'd1', 'gp',
          'lam1', 'lam2', 'G11', 'G12', 'G13', 'G21', 'G22', 'G23', 'G31',
          'G32', 'G33', 'sy', 'i')
RECIPROCALS = ('qi', 'gi', 'Bi', 'd1i', 'gpi', 'k1i', 'k2i')

RING, *GENERATORS = ring(STATES + OTHERS + RECIPROCALS, ZZ)
SYMBOLS = SimpleNamespace(**dict(zip(STATES + OTHERS + RECIPROCALS,
                                     GENERATORS, strict=True)))


def gamma(s, symmetric=True):
    """Gamma's rows: the symmetric one of the page, or any 3x3 matrix."""
    if symmetric:
        return ((s.G11, s.G12, s.G13), (s.G12, s.G22, s.G23),
                (s.G13, s.G23, s.G33))
    return ((s.G11, s.G12, s.G13), (s.G21, s.G22, s.G23),
            (s.G31, s.G32, s.G33))


def adjugate(G):
    """The adjugate of a 3x3 matrix (Gamma^{-1} = adj(Gamma)/det(Gamma))."""
    (a, b, c), (d, e, f), (g, h, k) = G
    return ((e * k - f * h, c * h - b * k, b * f - c * e),
            (f * g - d * k, a * k - c * g, c * d - a * f),
            (d * h - e * g, b * g - a * h, a * e - b * d))


def determinant(G):
    (a, b, c), (d, e, f), (g, h, k) = G
    return a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g)


def times(M, x):
    return tuple(dot(row, x) for row in M)


def dot(x, z):
    return sum(xj * zj for xj, zj in zip(x, z, strict=True))


def observer_p0(s):
    """P0's diagonal as the page gives it (its off-diagonal is -1)."""
    p11 = (1 + s.k2) * s.k1i
    p22 = (1 + s.k2 + s.k1**2) * s.k1i * s.k2i
    return p11, p22


#: Laws built from a misprint, by the correction they undo.
UNDONE = {
    1: "n designed for the printed eps' = A0 eps + n",
    2: "the update law with tau1 missing its Gamma",
    3: "the bracket of (13) on the estimates, not on their derivatives",
    4: "-omegabar'thetahat, the sign printed after (10)",
}


def page(s, sign_b0=1, undo=None, symmetric=True, ideal=True):
    """The closed loop as docs/derivation.md writes it.

    `s` holds the values of `STATES`, `OTHERS` and `RECIPROCALS` (ring
    generators, or numbers with the reciprocals consistent); `undo` the
    number of a correction to undo (`UNDONE`); `ideal` False drives the
    arm by ``s.i`` instead of the command.  Returns the law's outputs,
    every state's rate (in the order of `STATES`), the observer error,
    the error coordinates, 2 V2 and the dissipation rate.
    """
    b0 = sign_b0 * s.B
    G = gamma(s, symmetric)
    p11, p22 = observer_p0(s)
    P0 = ((p11, -1), (-1, p22))
    w = (s.qi, p11 * s.qi)              # P0^{-1} e2 = [1, p11]/(p11 p22 - 1)
    # Reference model (16).
    yr, yr_dot = s.x1d, s.x2d
    yr_ddot = -s.lam2 * s.x2d - s.lam1 * s.x1d + s.lam1 * s.v
    # Error coordinates and the quantities of the two steps.
    z1 = s.y - yr
    Psi = (s.c1 * z1 + s.xi02 - yr_dot + s.a1h * (s.xi12 - s.y)
           + s.a2h * s.xi22)
    z2 = s.v02 + s.ph * Psi
    g = s.ph * (s.c1 - s.a1h)
    omega = (s.xi12 - s.y, s.xi22, s.v02)
    rho = (s.xi12 - s.y, s.xi22, 0)
    omega_bar = (-g * omega[0], -g * omega[1], -g * omega[2] - z1)
    # The law (13), (14).
    tau1 = times(G, tuple(r * z1 for r in rho))
    if undo == 2:
        tau1 = tuple(r * z1 for r in rho)
    Gw = times(G, tuple(o * z2 for o in omega_bar))
    theta_hat_dot = tuple(t - x for t, x in zip(tau1, Gw, strict=True))
    p_hat_dot = s.gp * sign_b0 * z1 * Psi
    n = tuple(s.d1 * wj * (z1 + g * z2) for wj in w)
    if undo == 1:
        n = tuple(-nj for nj in n)
    beta2 = (s.ph * (s.c1 * (s.xi02 - yr_dot) + s.k2 * (s.y - s.xi01)
                     - s.a1h * (s.xi02 + s.k2 * s.xi11)
                     - s.a2h * (s.k2 * s.xi21 + s.sy) - yr_ddot)
             + s.gp * sign_b0 * Psi**2 * z1 - s.k2 * s.v01)
    theta_hat = (s.a1h, s.a2h, s.b0h)
    rates = theta_hat[:2] if undo == 3 else theta_hat_dot[:2]
    sign = -1 if undo == 4 else 1
    uc = (-s.c2 * z2 - beta2 + sign * dot(omega_bar, theta_hat)
          - s.ph * ((s.xi12 - s.y) * rates[0] + s.xi22 * rates[1] + n[1]))
    # Plant (11) and filters (15).
    derivatives = (
        s.eta2, b0 * (uc if ideal else s.i) - s.a1 * s.eta2 - s.a2 * s.sy,
        -s.k1 * s.xi01 + s.xi02 + s.k1 * s.y + n[0],
        -s.k2 * s.xi01 + s.k2 * s.y + n[1],
        -s.k1 * s.xi11 + s.xi12 - s.y, -s.k2 * s.xi11,
        -s.k1 * s.xi21 + s.xi22, -s.k2 * s.xi21 - s.sy,
        -s.k1 * s.v01 + s.v02, -s.k2 * s.v01 + uc,
        *theta_hat_dot, p_hat_dot, s.x2d, yr_ddot)
    # Observer error (2) from the true state x = [y, eta2 + a1 y] (12).
    eps = (s.y - (s.xi01 + s.a1 * s.xi11 + s.a2 * s.xi21 + b0 * s.v01),
           s.eta2 + s.a1 * s.y
           - (s.xi02 + s.a1 * s.xi12 + s.a2 * s.xi22 + b0 * s.v02))
    # 2 V2: eq. (5) plus z2^2/2, doubled (integer coefficients), with
    # Gamma^{-1} = adj(Gamma)/det(Gamma).
    theta_tilde = (s.a1 - s.a1h, s.a2 - s.a2h, b0 - s.b0h)
    p_tilde = sign_b0 * s.Bi - s.ph                       # 1/b0 - p_hat
    V2_twice = (z1**2
                + dot(theta_tilde, times(adjugate(G), theta_tilde)) * s.gi
                + s.B * s.gpi * p_tilde**2
                + dot(eps, times(P0, eps)) * s.d1i + z2**2)
    dissipation = s.c1 * z1**2 + s.c2 * z2**2 + dot(eps, eps) * s.d1i
    return SimpleNamespace(
        uc=uc, n=n, derivatives=derivatives, eps=eps, z1=z1, z2=z2,
        V2_twice=V2_twice, dissipation=dissipation, P0=P0, w=w, b0=b0)


def clear(R, u, x):
    """R times the power of x that clears the reciprocal u = 1/x from it."""
    k = GENERATORS.index(u)
    parts = {}
    for monom, coeff in R.items():
        parts.setdefault(monom[k], {})[
            monom[:k] + (0,) + monom[k + 1:]] = coeff
    if not parts:
        return R
    top = max(parts)
    return sum((RING.from_dict(part) * x**(top - j)
                for j, part in parts.items()), RING.zero)


def numerator(R, symmetric=True):
    """R with every reciprocal cleared: zero iff R is identically zero."""
    s = SYMBOLS
    p11, p22 = observer_p0(s)
    for u, x in ((s.qi, p11 * p22 - 1),
                 (s.gi, determinant(gamma(s, symmetric))),
                 (s.Bi, s.B), (s.d1i, s.d1), (s.gpi, s.gp), (s.k1i, s.k1),
                 (s.k2i, s.k2)):
        R = clear(R, u, x)
    return R


def value_at(R, rng, symmetric=True):
    """R at a random rational point, exactly, the reciprocals consistent.

    ``sin y`` is a rational of its own there, as it is a symbol of its own
    in the identity.
    """
    point = {name: Fraction(int(rng.integers(1, 50)), int(rng.integers(1, 50)))
             * int(rng.choice([-1, 1])) for name in STATES + OTHERS}
    for name in ('B', 'd1', 'gp', 'k1', 'k2'):
        point[name] = abs(point[name])
    s = SimpleNamespace(**point)
    p11 = (1 + s.k2) / s.k1
    p22 = (1 + s.k2 + s.k1**2) / (s.k1 * s.k2)
    point.update(qi=1 / (p11 * p22 - 1), Bi=1 / s.B, d1i=1 / s.d1,
                 gpi=1 / s.gp, k1i=1 / s.k1, k2i=1 / s.k2,
                 gi=1 / determinant(gamma(s, symmetric)))
    values = [point[name] for name in STATES + OTHERS + RECIPROCALS]
    return sum(int(coeff) * math.prod(
        value**power for value, power in zip(values, monom, strict=True)
        if power)
        for monom, coeff in R.items())


def residual(loop):
    """2 (dV2/dt + dissipation), dV2/dt by the chain rule along the loop."""
    return sum((loop.V2_twice.diff(x) * rate for x, rate in
                zip(GENERATORS[:len(STATES)], loop.derivatives,
                    strict=True)),
               2 * loop.dissipation)


def test_p0_solves_the_lyapunov_equation_and_gives_the_correction():
    """The page's closed forms: A0' P0 + P0 A0 = -2I and P0 w = e2."""
    s = SYMBOLS
    loop = page(s)
    A0 = ((-s.k1, 1), (-s.k2, 0))
    P0, w = loop.P0, loop.w
    for r in range(2):
        for c in range(2):
            entry = sum(A0[k][r] * P0[k][c] + P0[r][k] * A0[k][c]
                        for k in range(2)) + 2 * (r == c)
            assert numerator(entry) == 0
    assert numerator(dot(P0[0], w)) == 0
    assert numerator(dot(P0[1], w) - 1) == 0


@pytest.mark.parametrize('sign_b0', [1, -1])
def test_the_identity_holds_identically_with_an_ideal_current(sign_b0):
    loop = page(SYMBOLS, sign_b0)
    assert numerator(residual(loop)) == 0


def test_the_page_s_residual_is_zero_at_a_rational_point():
    """The exact evaluation that shows the misprints' residuals below."""
    assert value_at(residual(page(SYMBOLS)), np.random.default_rng(5)) == 0


@pytest.mark.parametrize('undo', UNDONE, ids=UNDONE.values())
def test_the_identity_fails_with_a_correction_undone(undo):
    """A residual that is not zero at one point is not identically zero."""
    residual_ = residual(page(SYMBOLS, undo=undo))
    assert value_at(residual_, np.random.default_rng(5)) != 0


def test_the_identity_needs_a_symmetric_gamma():
    """Clarification A: with Gamma not symmetric the estimates' terms stay."""
    residual_ = residual(page(SYMBOLS, symmetric=False))
    assert value_at(residual_, np.random.default_rng(5), symmetric=False) \
        != 0


def test_the_real_current_adds_the_page_s_one_term():
    """Through the motor: V2' = -dissipation + (b0/d1) eps' P0 e2 (i - uc)."""
    s = SYMBOLS
    loop = page(s, ideal=False)
    P0_e2 = (loop.P0[0][1], loop.P0[1][1])
    extra = loop.b0 * s.d1i * dot(loop.eps, P0_e2) * (s.i - loop.uc)
    assert numerator(residual(loop) - 2 * extra) == 0


def random_point(rng, sign_b0):
    """Numbers for every symbol, the reciprocals consistent with them."""
    values = dict(zip(STATES, rng.normal(size=len(STATES)), strict=True))
    values.update(
        v=rng.normal(), a1=rng.uniform(0, 2), a2=rng.uniform(0, 50),
        B=rng.uniform(1, 30), c1=rng.uniform(1, 10), c2=rng.uniform(1, 10),
        k1=rng.uniform(5, 40), k2=rng.uniform(20, 200),
        d1=rng.uniform(0.5, 5), gp=rng.uniform(0.2, 5),
        lam1=rng.uniform(4, 30), lam2=rng.uniform(2, 12),
        i=rng.normal())
    values['sy'] = math.sin(values['y'])
    values['b0h'] *= 10
    values['ph'] = values['ph'] / 10 + sign_b0 / values['B']
    basis = rng.normal(size=(3, 3))
    G = basis @ basis.T + 0.2 * np.eye(3)               # symmetric, > 0
    values.update({f'G{r + 1}{c + 1}': float(G[r, c])
                   for r in range(3) for c in range(3)})
    s = SimpleNamespace(**values)
    p11 = (1 + s.k2) / s.k1
    p22 = (1 + s.k2 + s.k1**2) / (s.k1 * s.k2)
    s.qi, s.gi = 1 / (p11 * p22 - 1), 1 / float(np.linalg.det(G))
    s.Bi, s.d1i, s.gpi = 1 / s.B, 1 / s.d1, 1 / s.gp
    s.k1i, s.k2i = 1 / s.k1, 1 / s.k2
    return s, G


@pytest.mark.parametrize('sign_b0', [1, -1])
def test_the_code_computes_the_page_s_formulas(sign_b0):
    rng = np.random.default_rng(27 + sign_b0)
    for _ in range(20):
        s, G = random_point(rng, sign_b0)
        loop = page(s, sign_b0)
        gains = (s.c1, s.c2, s.k1, s.k2, s.d1, s.gp, *G.ravel().tolist())
        filters = (s.xi01, s.xi02, s.xi11, s.xi12, s.xi21, s.xi22, s.v01,
                   s.v02)
        estimates = (s.a1h, s.a2h, s.b0h, s.ph)
        (yr, yr_dot, yr_ddot), reference_rates = \
            REFERENCE_KERNEL.output_and_update(0.0, s.x1d, s.x2d, s.v,
                                               s.lam1, s.lam2)
        (i_ref, n1, n2, *_), estimate_rates = LAW_KERNEL.output_and_update(
            0.0, *estimates, s.y, yr, yr_dot, yr_ddot, *filters, *gains,
            float(sign_b0), 1.0)
        filter_rates = KFILTERS_KERNEL.update(0.0, *filters, s.y, i_ref, n1,
                                              n2, s.k1, s.k2)
        arm_rates = ARM_KERNEL.update(0.0, s.y, s.eta2, i_ref, s.a1, s.a2,
                                      loop.b0)
        (eps1, eps2, z1, z2, V, rate, _), _ = \
            MONITOR_KERNEL.output_and_update(
                0.0, 0.0, s.y, s.eta2, yr, yr_dot, *filters, *estimates,
                s.a1, s.a2, loop.b0, *gains)
        code = [*arm_rates, *filter_rates, *estimate_rates,
                *reference_rates, i_ref, n1, n2, eps1, eps2, z1, z2, V, rate]
        expected = [*loop.derivatives, loop.uc, *loop.n, *loop.eps, loop.z1,
                    loop.z2, loop.V2_twice / 2, loop.dissipation]
        np.testing.assert_allclose(code, expected, rtol=1e-10, atol=1e-10)


# The page's numbering of its corrections, and every citation of it.

#: Headings of the page's list: ``### Correction 1: ...``,
#: ``### Clarification A: ...``, ``### Choice C: ...``.
LABEL = re.compile(r'^### (Correction|Clarification|Choice) (\w+)\b', re.M)
#: A numbered citation anywhere: "correction 3", "Corrections 1-4",
#: "clarification A", "choice C" (the word in any case).
CITATION = re.compile(
    r'\b((?i:corrections?|clarifications?|choices?)) '
    r'((?:[1-9A-Z]\b(?:-|–|, | and | or )?)+)')


def cited_in(text):
    """(kind, label) of every numbered citation in `text`."""
    cited = set()
    for kind, labels in CITATION.findall(text):
        kind = kind.lower().rstrip('s')
        for first, last in re.findall(r'([1-9A-Z])(?:[-–]([1-9A-Z]))?',
                                      labels):
            for code in range(ord(first), ord(last or first) + 1):
                cited.add((kind, chr(code)))
    return cited


def test_every_cited_correction_is_on_the_page():
    text = PAGE.read_text()
    labels = [(kind.lower(), label) for kind, label in LABEL.findall(text)]
    numbers = [label for kind, label in labels if kind == 'correction']
    assert numbers == [str(k) for k in range(1, len(numbers) + 1)]
    others = [label for kind, label in labels if kind != 'correction']
    assert others == [chr(ord('A') + k) for k in range(len(others))]
    files = [ROOT / 'README.md', *(ROOT / 'docs').glob('*.md'),
             *(ROOT / 'notebooks').rglob('*.ipynb'),
             *(path for folder in ('blocks', 'systems', 'tests')
               for path in (ROOT / folder).rglob('*.py'))]
    unknown = {}
    for path in files:
        for cited in cited_in(path.read_text()) - set(labels):
            unknown.setdefault(cited, []).append(path.name)
    assert not unknown, f"cited, not on docs/derivation.md: {unknown}"


def test_the_citation_check_reads_ranges_and_lists():
    assert cited_in('corrections 1-4, clarification A and choice C') == {
        ('correction', '1'), ('correction', '2'), ('correction', '3'),
        ('correction', '4'), ('clarification', 'A'), ('choice', 'C')}
    assert cited_in("Newton's corrections of the filter corrections") \
        == set()


def test_the_page_s_current_loop_numbers_are_the_nominal_loop_s():
    """Ti = L/R nearly cancels the armature pole: the numbers quoted."""
    text = PAGE.read_text()
    p, kp, Ti = NOMINAL_PLANT, NOMINAL_GAINS['kp'], NOMINAL_GAINS['Ti']
    a1, a2, b0, a3, a4, a5 = (p[k] for k in ('a1', 'a2', 'b0', 'a3', 'a4',
                                             'a5'))
    # Arm and armature at the hanging position y = 0, voltage in.
    armature = np.linalg.eigvals([[0, 1, 0], [-a2, -a1, b0],
                                  [0, -a3, -a4]]).real.min()
    # The same with the PI loop closed (command held at zero).
    closed = np.sort(np.linalg.eigvals(
        [[0, 1, 0, 0], [-a2, -a1, b0, 0], [0, -a3, -a4 - a5 * kp, a5],
         [0, 0, -kp / Ti, 0]]).real)[:2]
    for quoted in (f'{armature:.2f}', f'{-a4 + a3 * b0 / a4:.2f}',
                   f'{-1 / Ti:.0f}', f'{closed[0]:.1f}', f'{closed[1]:.2f}',
                   f'{-kp * a5:.0f}'):
        assert quoted in text, quoted
