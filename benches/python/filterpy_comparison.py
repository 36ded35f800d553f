"""Seconds to filter the full reference path (sim1): flexrobot's batch EKF against the
same EKF assembled from filterpy on the same model.

    pip install filterpy        # once, into the environment with flexrobot
    python benches/python/filterpy_comparison.py

filterpy's ExtendedKalmanFilter gets the very same discrete model, Jacobians and
covariances: its predict step calls flexrobot's DiscreteModel.step_jacobians and its
update calls Robot.measurement_jacobian once per sample (the fastest a filterpy user can
get — a NumPy model would be slower still). Both filters start from the same prior; the
script checks they agree, then prints the medians of several timed runs and the ratio.
This is a benchmark script, not a test.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import flexrobot


def time_it(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def filterpy_ekf(robot, model, data, x0, p0, q, r):
    from filterpy.kalman import ExtendedKalmanFilter

    class RobotEKF(ExtendedKalmanFilter):
        def predict_x(self, u=0):
            x_next, a, _ = model.step_jacobians(self.x, u)
            self.F = a
            self.x = x_next

    n = robot.n_state
    ekf = RobotEKF(dim_x=n, dim_z=robot.n_measurement, dim_u=robot.n_input)
    ekf.x = x0.copy()
    ekf.P = p0.copy()
    ekf.Q = q
    ekf.R = r

    def h_jac(x):
        return robot.measurement_jacobian(x, ekf._u)[1]

    def hx(x):
        return robot.measurement(x, ekf._u)

    out = np.empty((len(data), n))
    for k in range(len(data)):
        ekf._u = data.u[k]
        ekf.update(data.z[k], h_jac, hx)
        out[k] = ekf.x
        # filterpy's predict: predict_x (above) then P = F P Fᵀ + Q
        ekf.predict(u=data.u[k])
    return out


class NumpyTwoAxis:
    """MODEL.md's robot written in NumPy, as a filterpy user would: f, h, Euler, and
    forward-difference Jacobians (8 extra evaluations of f and of h per sample)."""

    def __init__(self, robot, ts):
        p = robot.params()
        a = p["arm"]
        self.l1, self.l2, self.g = a["l1"], a["l2"], a["g"]
        self.a1 = a["i1"] + a["m1"] * (a["c1"] * a["l1"]) ** 2 + a["m2"] * a["l1"] ** 2
        self.b = a["i2"] + a["m2"] * (a["c2"] * a["l2"]) ** 2
        self.aa = a["m2"] * a["l1"] * a["c2"] * a["l2"]
        self.g1 = a["g"] * (a["m1"] * a["c1"] * a["l1"] + a["m2"] * a["l1"])
        self.g2 = a["g"] * a["m2"] * a["c2"] * a["l2"]
        j = p["joints"]
        self.k1 = np.array([q["k1"] for q in j])
        self.k3 = np.array([q["k3"] for q in j])
        self.d = np.array([q["damping"] for q in j])
        self.fv = np.array([q["viscous_friction"] for q in j])
        self.fc = np.array([q["coulomb_friction"] for q in j])
        self.alpha = np.array([q["coulomb_smoothing"] for q in j])
        self.mm = np.array([q["motor_inertia"] * q["gear_ratio"] ** 2 for q in j])
        self.ts = ts

    def qdd_arm(self, x):
        qa, qm, qad, qmd = x[0:2], x[2:4], x[4:6], x[6:8]
        s2, c2 = np.sin(qa[1]), np.cos(qa[1])
        m = np.array([[self.a1 + self.b - 2 * self.aa * s2, self.b - self.aa * s2], [self.b - self.aa * s2, self.b]])
        h = -self.aa * c2
        c = np.array([h * (2 * qad[0] * qad[1] + qad[1] ** 2), -h * qad[0] ** 2])
        cphi = np.cos(qa[0] + qa[1])
        g = np.array([-self.g1 * np.sin(qa[0]) - self.g2 * cphi, -self.g2 * cphi])
        delta = qa - qm
        A = self.d * (qad - qmd) + self.k1 * delta + self.k3 * delta**3
        return np.linalg.solve(m, -c - g - A), A

    def f(self, x, u):
        qdd, A = self.qdd_arm(x)
        qmd = x[6:8]
        kappa = -(self.fv * qmd + self.fc * np.tanh(self.alpha * qmd))
        return np.concatenate([x[4:8], qdd, (A + kappa + u) / self.mm])

    def step(self, x, u):
        return x + self.ts * self.f(x, u)

    def h(self, x, u):
        qdd, _ = self.qdd_arm(x)
        q1, q2 = x[0], x[1]
        phi, phid, phidd = q1 + q2, x[4] + x[5], qdd[0] + qdd[1]

        def rot(t, v):
            return np.array([v[0] * np.cos(t) + v[1] * np.sin(t), -v[0] * np.sin(t) + v[1] * np.cos(t)])

        e, w = np.array([0.0, self.l1]), np.array([self.l2, 0.0])
        se, sw = np.array([e[1], -e[0]]), np.array([w[1], -w[0]])
        a = rot(-q2, qdd[0] * se - x[4] ** 2 * e) + phidd * sw - phid**2 * w + rot(-phi, np.array([0.0, self.g]))
        return np.concatenate([x[2:4], a])

    def jac(self, fun, x, u, m):
        f0 = fun(x, u)
        j = np.empty((m, x.size))
        for c in range(x.size):
            e = 1e-7 if c < 4 else 1e-5
            xp = x.copy()
            xp[c] += e
            j[:, c] = (fun(xp, u) - f0) / e
        return j


def filterpy_numpy_ekf(npm, data, x0, p0, q, r):
    from filterpy.kalman import ExtendedKalmanFilter

    class NumpyEKF(ExtendedKalmanFilter):
        def predict_x(self, u=0):
            self.F = npm.jac(npm.step, self.x, u, 8)
            self.x = npm.step(self.x, u)

    ekf = NumpyEKF(dim_x=8, dim_z=4, dim_u=2)
    ekf.x, ekf.P, ekf.Q, ekf.R = x0.copy(), p0.copy(), q, r
    out = np.empty((len(data), 8))
    for k in range(len(data)):
        u = data.u[k]
        ekf.update(data.z[k], lambda x: npm.jac(npm.h, x, u, 4), lambda x: npm.h(x, u))
        out[k] = ekf.x
        ekf.predict(u=u)
    return out


def main() -> None:
    data = flexrobot.simulate("sim1", seed=1)
    robot = flexrobot.Robot.nominal()
    for scheme in ("euler", "rk4"):
        ours = flexrobot.Filter(robot, kind="ekf", scheme=scheme, noise="additive", joseph=False)
        x0, p0 = ours.prior(data)
        model = flexrobot.DiscreteModel(robot, scheme, data.ts, 1)
        t_ours, est = time_it(lambda: ours.run(data, x0, p0), repeat=20)
        t_fp, x_fp = time_it(lambda: filterpy_ekf(robot, model, data, x0, p0, ours.Q, ours.R), repeat=3)
        agree = np.abs(x_fp - est.x).max()
        print(
            f"EKF-{scheme}: {len(data)} samples  flexrobot {t_ours * 1e3:8.2f} ms ({t_ours / len(data) * 1e6:.2f} µs/sample)"
            f"   filterpy {t_fp * 1e3:9.1f} ms ({t_fp / len(data) * 1e6:.1f} µs/sample)"
            f"   ratio {t_fp / t_ours:7.0f}×   max |x̂ difference| {agree:.1e}"
        )
    ours = flexrobot.Filter(robot, kind="ekf", scheme="euler", noise="additive", joseph=False)
    x0, p0 = ours.prior(data)
    t_ours, est = time_it(lambda: ours.run(data, x0, p0), repeat=20)
    npm = NumpyTwoAxis(robot, data.ts)
    t_np, x_np = time_it(lambda: filterpy_numpy_ekf(npm, data, x0, p0, ours.Q, ours.R), repeat=1)
    tool_np = robot.tool_position(x_np[:, :2])
    print(
        f"EKF-euler, model in NumPy with forward-difference Jacobians: filterpy {t_np:7.2f} s "
        f"({t_np / len(data) * 1e6:.0f} µs/sample)   ratio {t_np / t_ours:7.0f}×   "
        f"mean tool error: flexrobot {1e3 * est.tool_error(data).mean():.4f} mm, "
        f"filterpy+NumPy {1e3 * np.linalg.norm(data.p_true - tool_np, axis=1).mean():.4f} mm"
    )


if __name__ == "__main__":
    main()
