"""The design of models::ode::Rk84, the flexible plants' integrator: an
eight-stage, fourth-order Runge-Kutta method in Williamson's 2N-storage form
(w <- a_i w + h f(x), x <- x + b_i w) for oscillations of up to 3.6 rad of
phase per step.

1. The stability polynomial R(z) = sum_{k<=4} z^k/k! + sum_{k=5..8} g_k z^k:
   g_5..g_8 minimize max |R(ix) - e^{ix}| over 0 <= x <= 3.6 subject to
   |R(ix)| <= 1 up to x = 4 (Nelder-Mead on a penalty, from 60 seeded
   starts).
2. The fifteen a_2..a_8, b_1..b_8 that satisfy the eight order conditions for
   fourth order on nonlinear f and R's g_5..g_8 (least squares from 100
   seeded starts). Of the solutions, those with every stage time c_i in
   [0, 1] and no coefficient beyond 3 in magnitude; the one printed first has
   the smallest fifth-order error coefficients.

It then prints the chosen method's amplitude loss and frequency shift on the
undamped oscillator, and its stability bound on the imaginary axis.

A design tool, not part of the tests (which check the method's properties in
models/src/ode.rs). Needs numpy and scipy, pinned in
bench/requirements-design.txt:
  python3 -m venv /tmp/rk && /tmp/rk/bin/python -m pip install -r bench/requirements-design.txt
  /tmp/rk/bin/python bench/design_runge_kutta.py        # about 5 minutes
With those versions it prints the coefficients of models/src/ode.rs digit
for digit.
"""

import cmath
import math

import numpy as np
from scipy.optimize import least_squares, minimize

STAGES = 8
ACCURATE = 3.6  # omega*h up to which R(ix) follows e^{ix}
STABLE = 4.0  # omega*h up to which |R(ix)| <= 1


def polynomial(g, x):
    """R(ix) with free coefficients g_5..g_s."""
    z = 1j * x
    fourth = sum(z**k / math.factorial(k) for k in range(5))
    return fourth + sum(gk * z ** (k + 5) for k, gk in enumerate(g))


def design_polynomial():
    xs = np.linspace(0.01, ACCURATE, 200)
    xs_stable = np.linspace(0.01, STABLE, 400)
    error = lambda g: np.max(np.abs(polynomial(g, xs) - np.exp(1j * xs)))
    growth = lambda g: np.max(np.abs(polynomial(g, xs_stable))) - 1
    penalized = lambda g: error(g) + 1e3 * max(0.0, growth(g))
    taylor = np.array([1 / math.factorial(k) for k in range(5, STAGES + 1)])
    rng = np.random.default_rng(0)
    best = None
    for _ in range(60):
        g = taylor * (1 + 0.3 * rng.standard_normal(STAGES - 4))
        for xatol, fatol in [(1e-12, 1e-14), (1e-13, 1e-15)]:
            g = minimize(penalized, g, method="Nelder-Mead",
                         options=dict(maxiter=20000, xatol=xatol, fatol=fatol)).x
        if growth(g) <= 1e-9 and (best is None or error(g) < error(best)):
            best = g
    return best


def butcher(p):
    """The Butcher matrix and weights of the 2N coefficients p = (a_2..a_s, b_1..b_s)."""
    s = STAGES
    a = np.concatenate([[0.0], p[: s - 1]])
    b = p[s - 1:]
    m = np.zeros((s + 1, s))
    for i in range(1, s + 1):
        for j in range(i):
            total, product = 0.0, 1.0
            for l in range(j, i):
                if l > j:
                    product *= a[l]
                total += b[l] * product
            m[i, j] = total
    return m[:s, :], m[s, :]


def conditions(p, g):
    """The eight order conditions of order four, then R's g_5..g_s (scaled by k!)."""
    A, w = butcher(p)
    c = A.sum(1)
    one = np.ones(STAGES)
    residual = [
        w @ one - 1, w @ c - 1 / 2, w @ c**2 - 1 / 3, w @ (A @ c) - 1 / 6,
        w @ c**3 - 1 / 4, w @ (c * (A @ c)) - 1 / 8, w @ (A @ c**2) - 1 / 12,
        w @ (A @ (A @ c)) - 1 / 24,
    ]
    v = one.copy()
    for k in range(1, STAGES + 1):
        coefficient = w @ v
        v = A @ v
        if k >= 5:
            residual.append((coefficient - g[k - 5]) * math.factorial(k))
    return np.array(residual)


def fifth_order_error(p):
    """The 2-norm of the nine fifth-order error coefficients (Phi - 1/gamma)/sigma."""
    A, w = butcher(p)
    c = A.sum(1)
    Ac = A @ c
    terms = [
        (w @ c**4 - 1 / 5) / 24, (w @ (c**2 * Ac) - 1 / 10) / 2,
        (w @ (c * (A @ c**2)) - 1 / 15) / 2, w @ (c * (A @ Ac)) - 1 / 30,
        (w @ Ac**2 - 1 / 20) / 2, (w @ (A @ c**3) - 1 / 20) / 6,
        w @ (A @ (c * Ac)) - 1 / 40, (w @ (A @ (A @ c**2)) - 1 / 60) / 2,
        w @ (A @ (A @ Ac)) - 1 / 120,
    ]
    return math.sqrt(sum(t * t for t in terms))


def solve_coefficients(g):
    rng = np.random.default_rng(11)
    found = []
    for _ in range(100):
        start = np.concatenate([-rng.uniform(0.2, 2.0, STAGES - 1),
                                rng.uniform(0.05, 1.0, STAGES)])
        p = least_squares(lambda p: conditions(p, g), start, xtol=1e-15,
                          ftol=1e-15, gtol=1e-15, max_nfev=1500).x
        if np.max(np.abs(conditions(p, g))) >= 1e-13:
            continue
        c = butcher(p)[0].sum(1)
        if c.min() >= 0 and c.max() <= 1 and np.max(np.abs(p)) < 3:
            found.append((fifth_order_error(p), p))
    found.sort(key=lambda t: t[0])
    return found


def amplification(p, z):
    a = np.concatenate([[0.0], p[: STAGES - 1]])
    b = p[STAGES - 1:]
    y, w = 1 + 0j, 0j
    for ai, bi in zip(a, b):
        w = ai * w + z * y
        y = y + bi * w
    return y


def main():
    g = design_polynomial()
    print("g_5..g_8 =", [float(x) for x in g])
    found = solve_coefficients(g)
    print(len(found), "solutions with c in [0, 1]")
    error, p = found[0]
    print(f"fifth-order error {error:.3e}")
    print("a =", [0.0] + [float(x) for x in p[: STAGES - 1]])
    print("b =", [float(x) for x in p[STAGES - 1:]])
    print("c =", [float(x) for x in butcher(p)[0].sum(1)])
    for x in [0.2, 1.0, 1.8, 2.5, 3.0, 3.468, ACCURATE, STABLE]:
        r = amplification(p, 1j * x)
        shift = (cmath.phase(r) % (2 * math.pi)) / x - 1
        print(f"omega h = {x}: amplitude loss {1 - abs(r):+.3e}, frequency shift {shift:+.3e}")
    x = 0.0
    while abs(amplification(p, 1j * (x + 1e-3))) <= 1 + 1e-13:
        x += 1e-3
    print(f"stable on the imaginary axis to omega h = {x:.3f}")


if __name__ == "__main__":
    main()
