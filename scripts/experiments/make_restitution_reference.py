"""Regenerates data/reference/tsuji_restitution.csv: restitution coefficient and contact time of a
head-on collision under Hertz's law with Tsuji's damping, in the dimensionless form that every
pair and impact speed reduces to (src/core/normal_collision.hpp):

    x'' = -f,   f = x^{3/2} + alpha x^{1/4} x',   x(0) = 0, x'(0) = 1   (clamped: max(f, 0)),

time in units of T = (M_eff / (k_N sqrt(v)))^{2/5}, overlap in units of v T. restitution is
-x'(t_end), contact_time is t_end, the first return to x = 0.

Run: /usr/bin/python3 scripts/experiments/make_restitution_reference.py  (needs Debian's
python3-scipy, which the test suite does not: the table is in the repository).

Integrated with scipy's DOP853 (8th order, adaptive) at rtol = atol = 1e-13, near x = 0 with
the overlap as the independent variable, in which the equations are smooth (see collide). The
clamped law stops at the event f = 0, after which the force stays zero (x^{5/4} + alpha x' < 0
only grows more negative as x falls at constant x' < 0), so the rest of the contact is the
straight line x = x_s + x'_s (t - t_s). Checks made on every run (the script fails otherwise):
  * alpha = 0 against the closed form t_c = 2 (5/4)^{2/5} (2/5) B(2/5, 1/2), e = 1;
  * every row again at rtol = atol = 3e-14 (near the smallest scipy allows): the change, written in
    the last column as an estimate of the error of the written values, must
    stay below 1e-10 (the table claims 1e-10 in e and t_c).
Shares no code with the simulator.

usage: /usr/bin/python3 scripts/experiments/make_restitution_reference.py > data/reference/tsuji_restitution.csv
"""
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp


def collide(alpha, clamp, tol):
    """(contact_time, restitution) of the dimensionless collision, in three smooth pieces.

    The force is not smooth in t where x = 0 (x^{1/4}, x^{3/2}): at the start and at the end of
    the contact. There the overlap x = s^4 is the independent variable instead of t, in which
    the equations are polynomial:  dv/ds = -4 s^3 f / v = -4 s^9 / v - 4 alpha s^4,  dt/ds =
    4 s^3 / v  (clamped: f = s (s^5 + alpha v) held >= 0), regular while v != 0. Around the
    turning point (v = 0, x well above 0) t is the independent variable."""
    def f_of(x, v):
        r = math.sqrt(math.sqrt(x))
        f = x * math.sqrt(x) + alpha * r * v
        return max(f, 0.0) if clamp else f

    # A: in s from 0 until v = 1/2 (the turning point is further in).
    def rhs_s(s, y):
        v, t = y
        f = s ** 6 + alpha * s * v
        if clamp and f < 0:
            f = 0.0
        return [-4 * s ** 3 * f / v, 4 * s ** 3 / v]

    def slowed(s, y):
        return y[0] - 0.5

    slowed.terminal, slowed.direction = True, -1
    a = solve_ivp(rhs_s, (0.0, 2.0), [1.0, 0.0], method="DOP853", rtol=tol, atol=tol, events=[slowed])
    if not a.t_events[0].size:
        raise RuntimeError(f"alpha {alpha}: no turning point")
    s_a = a.t_events[0][0]
    v_a, t_a = a.y_events[0][0]
    x_a = s_a ** 4

    # B: in t through the turning point until x = x_a again (or, clamped, the force reaches zero).
    def rhs_t(t, y):
        return [y[1], -f_of(y[0], y[1])]

    def back(t, y):
        return y[0] - x_a if t > t_a + 1e-9 else 1.0

    back.terminal, back.direction = True, -1

    def release(t, y):
        r = math.sqrt(math.sqrt(max(y[0], 0.0)))
        return r ** 5 + alpha * y[1]

    release.terminal, release.direction = True, -1
    b = solve_ivp(rhs_t, (t_a, t_a + 100.0), [x_a, v_a], method="DOP853", rtol=tol, atol=tol,
                  events=[back, release] if clamp else [back])
    if clamp and b.t_events[1].size and (not b.t_events[0].size or b.t_events[1][0] < b.t_events[0][0]):
        t_s, (x_s, v_s) = b.t_events[1][0], b.y_events[1][0]
        return t_s - x_s / v_s, -v_s  # free flight from here on
    if not b.t_events[0].size:
        raise RuntimeError(f"alpha {alpha}: no rebound")
    t_b = b.t_events[0][0]
    v_b = b.y_events[0][0][1]

    # C: in s from s_a down to 0 (clamped: until the force reaches zero, then free flight).
    def release_s(s, y):
        return s ** 5 + alpha * y[0]

    release_s.terminal, release_s.direction = True, 1  # s decreases: the function increases... see below
    release_s.direction = 0
    c = solve_ivp(rhs_s, (s_a, 0.0), [v_b, t_b], method="DOP853", rtol=tol, atol=tol,
                  events=[release_s] if clamp else None)
    if clamp and c.t_events[0].size:
        s_s = c.t_events[0][0]
        v_s, t_s = c.y_events[0][0]
        return t_s - s_s ** 4 / v_s, -v_s
    v_end, t_end = c.y[:, -1]
    return t_end, -v_end


def main():
    # Closed form of the elastic Hertz collision.
    beta = math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    tc0 = 2 * 1.25 ** 0.4 * 0.4 * beta
    t, e = collide(0.0, False, 1e-13)
    if abs(t - tc0) > 1e-10 or abs(e - 1) > 1e-10:
        sys.exit(f"elastic check failed: t_c {t!r} vs {tc0!r}, e {e!r}")
    alphas = [0.0] + [float(a) for a in np.round(np.geomspace(0.002, 1.5, 50), 6)]  # written exactly (repr)
    print("# Hertz-Tsuji head-on collision, dimensionless: x'' = -x^{3/2} - alpha x^{1/4} x', x(0)=0, x'(0)=1 "
          "(clamped: the force max(.,0)); time unit (M_eff/(k_N sqrt(v)))^{2/5}")
    print("# made by: /usr/bin/python3 scripts/experiments/make_restitution_reference.py > "
          "data/reference/tsuji_restitution.csv (scipy DOP853 at rtol=atol=1e-13; last column: largest change "
          "of the four values against a run at 3e-14)")
    print(f"# check: alpha = 0 gives t_c = {t:.15g}, closed form {tc0:.15g}")
    print("alpha,restitution,contact_time,restitution_clamped,contact_time_clamped,change_at_3e-14")
    for a in alphas:
        row = []
        change = 0.0
        for clamp in (False, True):
            t, e = collide(a, clamp, 1e-13)
            t2, e2 = collide(a, clamp, 3e-14)
            change = max(change, abs(t - t2), abs(e - e2))
            row += [e, t]
        if change > 1e-10:
            sys.exit(f"alpha {a}: the values change by {change} at 3e-14")
        print(f"{a!r},{row[0]:.15g},{row[1]:.15g},{row[2]:.15g},{row[3]:.15g},{change:.2e}")


if __name__ == "__main__":
    main()
