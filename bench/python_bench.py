#!/usr/bin/env python3
"""The traction module against the scipy code a field engineer would write instead.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--points N] [--loop N]

Each ratio is measured in this one run on the same machine: set-points of N operating
points (default 10^6) against a scipy loop (brentq look-up + bounded minimize_scalar per
point, timed on --loop points and scaled to N) and a numpy dense grid (vectorised: 481
curve indices, 1001 slips, in chunks of 2000 points); a field fit of N points against scipy.optimize.curve_fit of the same model; the
paper-method calibration of data/soils.csv against curve_fit per curve + numpy polyfit.
Each pair also prints how far its answers are apart."""

import argparse
import os
import time

import numpy as np
from scipy.optimize import brentq, curve_fit, minimize_scalar

import traction

HERE = os.path.dirname(os.path.abspath(__file__))


def best_of(f, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


def kappa_prime(q, s):
    return q[0] - q[1] * np.exp(-q[2] * s) - q[3] * np.exp(-q[4] * s) - q[5] * s


def family_rows(cal):
    sub = cal.subparameters
    return np.array([sub[n] for n in ("a0", "c0", "b0", "c1", "b1", "d")])  # (6, 3)


def q_of_k(rows, k):
    k = np.asarray(k, dtype=float)
    return rows[:, 0, None] + rows[:, 1, None] * k + rows[:, 2, None] * k * k if k.ndim else rows @ np.array([1, k, k * k])


def scipy_setpoint(rows, n, s1, slip, kappa, rho_e, rho_i, sigma):
    target = kappa + rho_e
    f = lambda k: kappa_prime(rows @ np.array([1.0, k, k * k]), slip) - target
    k = brentq(f, 1.0, n, xtol=1e-12)
    q = rows @ np.array([1.0, k, k * k])

    def neg_j(s):
        kp = kappa_prime(q, s)
        kap = kp - rho_e
        return -(sigma * kap + (1 - sigma) * kap / (kp + rho_i) * (1 - s))

    return minimize_scalar(neg_j, bounds=(0.0, s1), method="bounded", options={"xatol": 1e-6}).x


def grid_setpoint(rows, n, s1, slip, kappa, rho_e, rho_i, sigma, chunk=2000):
    """Look-up on a dense k grid (interpolated) and the set-point on a dense slip grid."""
    ks = np.linspace(1.0, n, 481)
    qk = q_of_k(rows, ks)  # (6, K)
    ss = np.linspace(0.0, s1, 1001)
    out = np.empty(slip.size)
    for a in range(0, slip.size, chunk):
        b = min(a + chunk, slip.size)
        kp_at = kappa_prime(qk[:, None, :], slip[a:b, None])  # (m, K), increasing in k
        target = (kappa[a:b] + rho_e)[:, None]
        j = np.clip((kp_at < target).sum(axis=1), 1, ks.size - 1)
        lo, hi = kp_at[np.arange(b - a), j - 1], kp_at[np.arange(b - a), j]
        k = ks[j - 1] + (ks[j] - ks[j - 1]) * (target[:, 0] - lo) / (hi - lo)
        q = q_of_k(rows, k)  # (6, m)
        kp = kappa_prime(q[:, :, None], ss[None, :])  # (m, S)
        kap = kp - rho_e
        jv = sigma * kap + (1 - sigma) * kap / (kp + rho_i) * (1 - ss)
        out[a:b] = ss[np.argmax(jv, axis=1)]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--loop", type=int, default=2000)
    args = ap.parse_args()
    n_pts = args.points
    rng = np.random.default_rng(1)
    soils = os.path.join(HERE, "..", "data", "soils.csv")
    cal = traction.calibrate(soils)
    rows, n, s1 = family_rows(cal), cal.n, cal.s1
    rho_e, rho_i, sigma = 0.05, 0.04, 0.25

    # Operating points inside the family.
    slip = rng.uniform(0.05, 0.35, n_pts)
    k_true = rng.uniform(1.5, n - 0.5, n_pts)
    qs = q_of_k(rows, k_true)
    kappa = kappa_prime(qs, slip) - rho_e
    print(f"traction {traction.__version__}; {n_pts} operating points, family of {n} curves")

    t_tr, sp = best_of(lambda: cal.setpoint(slip, kappa, rho_e, rho_i, sigma))
    ok = sp["status"] == "ok"
    print(f"set-points: traction (double)        {t_tr:8.3f} s   {t_tr / n_pts * 1e9:8.1f} ns/point  ({ok.mean():.4f} ok)")
    t32, sp32 = best_of(lambda: cal.setpoint(slip.astype(np.float32), kappa.astype(np.float32), np.float32(rho_e),
                                             np.float32(rho_i), np.float32(sigma)))
    print(f"set-points: traction (float32)       {t32:8.3f} s   {t32 / n_pts * 1e9:8.1f} ns/point")
    m = min(args.loop, n_pts)
    t = time.perf_counter()
    loop = np.array([scipy_setpoint(rows, n, s1, slip[i], kappa[i], rho_e, rho_i, sigma) for i in range(m)])
    t_loop = (time.perf_counter() - t) / m * n_pts
    print(f"set-points: scipy loop (scaled)      {t_loop:8.3f} s   {t_loop / n_pts * 1e9:8.1f} ns/point  "
          f"(timed on {m}; max |diff| {np.max(np.abs(loop - sp['setpoint'][:m])):.1e})")
    t_grid, grid = best_of(lambda: grid_setpoint(rows, n, s1, slip, kappa, rho_e, rho_i, sigma), repeat=1)
    print(f"set-points: numpy dense grid         {t_grid:8.3f} s   {t_grid / n_pts * 1e9:8.1f} ns/point  "
          f"(max |diff| {np.max(np.abs(grid - sp['setpoint'])):.1e})")
    print(f"  ratio scipy loop / traction  {t_loop / t_tr:8.0f}")
    print(f"  ratio numpy grid / traction  {t_grid / t_tr:8.1f}")

    # Field fit of n_pts points: kappa = c0 (1 - e^-b0 s) + c1 (1 - e^-b1 s) - rho_e.
    s = rng.uniform(0.01, 0.5, n_pts)
    kk = 0.45 * (1 - np.exp(-11 * s)) + 0.12 * (1 - np.exp(-1.5 * s)) - 0.06 + rng.normal(0, 0.01, n_pts)
    t_ff, ff = best_of(lambda: traction.fit_field(s, kk), repeat=1)

    def model(s, c0, b0, c1, b1, re):
        return c0 * (1 - np.exp(-b0 * s)) + c1 * (1 - np.exp(-b1 * s)) - re

    t = time.perf_counter()
    popt, _ = curve_fit(model, s, kk, p0=[0.4, 8.0, 0.1, 1.0, 0.05],
                        bounds=([0, 0, 0, 0, -0.5], [5, 200, 5, 200, 0.5]))
    t_cf = time.perf_counter() - t
    p = ff["params"]
    print(f"field fit:  traction.fit_field        {t_ff:8.3f} s   (rmse {ff['rmse']:.6f})")
    print(f"field fit:  scipy curve_fit            {t_cf:8.3f} s   "
          f"(rmse {np.sqrt(np.mean((model(s, *popt) - kk) ** 2)):.6f}; a0 {popt[0] + popt[2]:.5f} vs {p['a0']:.5f})")
    print(f"  ratio curve_fit / traction   {t_cf / t_ff:8.1f}")

    # Calibration: the paper's three stages.
    t_cal, paper = best_of(lambda: traction.calibrate(soils, method="paper"), repeat=1)
    df = traction.reference_curves()

    def scipy_pipeline():
        fits, k50 = [], []
        for _, g in df.groupby("curve", sort=False):
            f = lambda s, a0, c0, b0, c1, b1: a0 - c0 * np.exp(-b0 * s) - c1 * np.exp(-b1 * s)
            q, _ = curve_fit(f, g["slip"], g["kappa_prime"], p0=[0.5, 0.4, 10, 0.1, 1],
                             bounds=(0, [1.5, 3, 200, 3, 200]))
            fits.append(q)
            k50.append(f(0.5, *q))
        fits, k50 = np.array(fits), np.array(k50)
        order = np.argsort(k50)
        stage2 = [np.polyfit(k50[order], fits[order, i], 2) for i in range(5)]
        ks = np.linspace(1, 25, 25)
        k50_n = np.interp(ks, np.linspace(1, 25, len(k50)), k50[order])
        params = np.array([np.polyval(c, k50_n) for c in stage2])
        return [np.polyfit(ks, params[i], 2) for i in range(5)]

    t_sp, _ = best_of(scipy_pipeline, repeat=1)
    print(f"calibration: traction (paper)          {t_cal:8.3f} s   (checks, conditions, report and header included)")
    print(f"calibration: scipy curve_fit + polyfit {t_sp:8.3f} s   (no conditions, no checks)")
    print(f"  ratio scipy pipeline / traction {t_sp / t_cal:8.2f}")


if __name__ == "__main__":
    main()
