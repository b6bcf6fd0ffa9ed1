#!/usr/bin/env python3
"""Coefficients of sim-core's logarithm polynomial (`fastmath::LN_POLY2`, model version 6).

ln m = 2 artanh s = 2s + 2s Q(z), z = s^2, Q(z) = sum_{j>=1} z^j/(2j+1), with
|s| <= 3 - 2 sqrt(2) after the reduction m in [sqrt(2)/2, sqrt(2)).
P(z) = Q(z)/z = sum_{j>=0} z^j/(2j+3) is truncated at 16 terms and economised
with the shifted Chebyshev polynomials of [0, L] down to degree 6, in exact
rational arithmetic (standard library only). Prints each coefficient of 2P as
f64 bits and the largest |dQ| on a grid of the interval.
"""
from decimal import Decimal, getcontext
from fractions import Fraction as F
from math import comb

getcontext().prec = 60
SMAX = Decimal(3) - 2 * Decimal(2).sqrt()
L = F(str(SMAX * SMAX * Decimal("1.0000001")))  # a little beyond the interval
TERMS, DEGREE = 16, 6


def chebyshev(k):
    """Coefficients (in t) of T_k(t)."""
    t = [[F(1)], [F(0), F(1)]]
    for n in range(2, k + 1):
        a = [F(0)] + [2 * x for x in t[n - 1]]
        b = t[n - 2] + [F(0)] * (len(a) - len(t[n - 2]))
        t.append([x - y for x, y in zip(a, b)])
    return t[k]


def shifted(k):
    """Coefficients (in z) of T_k(2z/L - 1)."""
    out = [F(0)] * (k + 1)
    for i, a in enumerate(chebyshev(k)):
        for m in range(i + 1):
            out[m] += a * comb(i, m) * 2**m * (-1) ** (i - m)
    return [o / L**m for m, o in enumerate(out)]


p = [F(1, 2 * j + 3) for j in range(TERMS)]
for k in range(TERMS - 1, DEGREE, -1):
    t = shifted(k)
    lead = p[k] / t[k]
    p = [x - lead * y for x, y in zip(p, t + [F(0)] * (len(p) - len(t)))]
p = p[: DEGREE + 1]
coef = [float(2 * x) for x in p]


def q_exact(z):
    return sum(F(1, 2 * j + 1) * z**j for j in range(1, 40))


worst = max(
    abs(z * sum(F(c) / 2 * z**m for m, c in enumerate(coef)) - q_exact(z))
    for z in (L * F(i, 400) for i in range(401))
)
for c in coef:
    print(c.hex(), repr(c / 2))
print("max |dQ| with the f64 coefficients:", float(worst))
