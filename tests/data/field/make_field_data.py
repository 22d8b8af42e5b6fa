#!/usr/bin/env python3
"""Writes the test data of tests/field.tests.cmake (deterministic; run from this folder).

points.csv   60 points of kappa(s) = kappa'(s; q) - rho_e with Gaussian noise 0.002,
             q from c0 = 0.40, b0 = 14, c1 = 0.20, b1 = 3 (a0 = c0 + c1), rho_e = 0.08.
log.csv      a 100 Hz sensor log of the tractor in vehicle.json on the same soil: it
             stands for 1 s, accelerates smoothly to 2 m/s within 1 s, and pulls while the
             slip ramps slowly from 2 % to 45 %, all wheels at one slip, mu_j = kappa'(s),
             level ground; with sensor drop-outs, a gap in the time stamps and a front
             load sensor reading 0 for 0.3 s.
"""
import math
import random

C0, B0, C1, B1, RHO_E = 0.40, 14.0, 0.20, 3.0, 0.08
G = 9.80665


def kappa_prime(s):
    return C0 * (1 - math.exp(-B0 * s)) + C1 * (1 - math.exp(-B1 * s))


def write_points():
    rng = random.Random(20150101)
    with open("points.csv", "w") as f:
        f.write("# synthetic drawbar points: c0 0.40, b0 14, c1 0.20, b1 3, rho_e 0.08, noise 0.002\n")
        f.write("slip,kappa\n")
        for j in range(60):
            s = 0.01 + 0.44 * j / 59
            f.write(f"{s:.6f},{kappa_prime(s) - RHO_E + rng.gauss(0, 0.002):.6f}\n")


# vehicle.json, kept in step by hand
MASS = 6500.0
TYRES = {"rear": (0.80, 0.467, 1.2, 14.0, 0.04), "front": (0.70, 0.40, 1.4, 9.0, 0.04)}
FRONT_LOAD = (14500.0, 15500.0)


def radius(axle, load):
    r0, width, pressure, _, _ = TYRES[axle]
    return r0 - load / (2 * math.pi * 1e5 * pressure * math.sqrt(r0 * width / 2))


def write_log():
    ts, duration, v = 0.01, 30.0, 2.0
    rear = (MASS * G - sum(FRONT_LOAD)) / 2
    loads = [rear, rear, FRONT_LOAD[0], FRONT_LOAD[1]]
    axles = ["rear", "rear", "front", "front"]
    cols = ["time", "torque_rl", "torque_rr", "torque_fl", "torque_fr", "omega_rl", "omega_rr",
            "omega_fl", "omega_fr", "speed", "load_fl", "load_fr", "draft"]
    with open("log.csv", "w") as f:
        f.write("# simulated 100 Hz log, see make_field_data.py\n")
        f.write(",".join(cols) + "\n")
        n = int(round(duration / ts))
        for i in range(n + 1):
            t = i * ts
            if 12.0 < t < 12.5:  # the logger stalled: a gap in the time stamps
                continue
            # Speed 0 until 1 s, then v (1 - cos(pi (t - 1))) / 2 up to 2 s, then v.
            u = min(max(t - 1.0, 0.0), 1.0)
            speed = v * (1 - math.cos(math.pi * u)) / 2
            accel = v * math.pi * math.sin(math.pi * u) / 2 if 0.0 < u < 1.0 else 0.0
            moving = t > 1.0
            s = 0.02 + 0.43 * max(0.0, t - 2.0) / (duration - 2.0)
            s_dot = 0.43 / (duration - 2.0) if t > 2.0 else 0.0
            mu = kappa_prime(s) if moving else 0.0
            row = [t]
            torques, omegas = [], []
            for j in range(4):
                r = radius(axles[j], loads[j])
                inertia, rho_i = TYRES[axles[j]][3], TYRES[axles[j]][4]
                omega = speed / (r * (1 - s))
                omega_dot = accel / (r * (1 - s)) + speed * s_dot / (r * (1 - s) ** 2)
                torque = inertia * omega_dot + r * loads[j] * (mu + rho_i)
                torques.append(torque)
                omegas.append(omega)
            # Standing, the brakes hold whatever the drive train does not (draft 0).
            draft = sum(mu * l for l in loads) - RHO_E * MASS * G - MASS * accel if moving else 0.0
            load_fl = FRONT_LOAD[0] if not (20.0 <= t < 20.3) else 0.0  # wheel lifted
            cells = [f"{t:.2f}"] + [f"{x:.6f}" for x in torques + omegas] + [
                f"{speed:.6f}", f"{load_fl:.3f}", f"{FRONT_LOAD[1]:.3f}", f"{draft:.4f}"]
            if i in (900, 1500):
                cells[2] = ""  # drop-out of a torque sensor
            if i == 1600:
                cells[7] = "NaN"
            f.write(",".join(cells) + "\n")


if __name__ == "__main__":
    write_points()
    write_log()
