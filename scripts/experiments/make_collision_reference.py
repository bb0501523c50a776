"""Regenerates data/collision_reference.csv: contact time and restitution coefficient of a
binary head-on collision under the paper's normal law, for the 1D overlap ODE

    xi'' = -F_N / M_eff,   F_N = k_N xi^{3/2} + gamma_N M_eff xi'   (clamped: max(F_N, 0)),

solved by classical RK4 at 1e-6 s, checked against a run at 2e-6 s (the file records the
difference), with the end of contact interpolated inside the last step. Pure Python, on
purpose sharing no code with the simulator or its C++ tests.

usage: /usr/bin/python3 scripts/experiments/make_collision_reference.py > data/collision_reference.csv
"""
import math

K_N = 100.0
M_EFF = 0.5


def collide(speed, gamma, clamp, h, max_time=5.0):
    def accel(xi, rate):
        pos = xi if xi > 0 else 0.0
        f = K_N * pos * math.sqrt(pos) + gamma * M_EFF * rate
        if clamp and f < 0:
            f = 0.0
        return -f / M_EFF

    xi, rate, t = 0.0, speed, 0.0
    while t < max_time:
        k1x, k1v = rate, accel(xi, rate)
        k2x, k2v = rate + 0.5 * h * k1v, accel(xi + 0.5 * h * k1x, rate + 0.5 * h * k1v)
        k3x, k3v = rate + 0.5 * h * k2v, accel(xi + 0.5 * h * k2x, rate + 0.5 * h * k2v)
        k4x, k4v = rate + h * k3v, accel(xi + h * k3x, rate + h * k3v)
        xi_next = xi + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        rate_next = rate + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if xi_next <= 0 and t > 0:
            frac = xi / (xi - xi_next)
            return t + frac * h, -(rate + frac * (rate_next - rate)) / speed
        xi, rate, t = xi_next, rate_next, t + h
    return float("nan"), 0.0


print("# binary head-on collision, k_N = 100 N/m^1.5, M_eff = 0.5 kg; made by scripts/experiments/make_collision_reference.py")
print("speed_m_s,gamma_N_1_s,clamp,contact_time_s,restitution,contact_time_change_at_2h,restitution_change_at_2h")
for clamp in (0, 1):
    for gamma in (0.0, 0.5, 2.0):
        for speed in (0.3, 1.0, 3.0, 10.0):
            tc, e = collide(speed, gamma, clamp, 1e-6)
            tc2, e2 = collide(speed, gamma, clamp, 2e-6)
            print(f"{speed},{gamma},{clamp},{tc:.12g},{e:.12g},{abs(tc - tc2):.2e},{abs(e - e2):.2e}")
