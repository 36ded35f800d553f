"""The time-varying ALS in Rust (tuner::als_time_varying) equals an independent NumPy
implementation of the same estimator (the one the project shipped before the port),
kept here as the reference: the same filter with guess × MODEL.md's covariances, its
linearisations along the trajectory, the per-unit-θ covariance recursion, the normal
equations of the lagged innovation products and the box QP θ ≥ 0."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot
from flexrobot import _core


def numpy_als_time_varying(
    data, scheme: str, robot, lags: int, burn_in: int, guess: float, trace_penalty: float
) -> tuple:
    nx, nz, nw = robot.n_state, robot.n_measurement, robot.n_disturbance
    m = len(data)
    if lags < 1:
        raise ValueError(f"the time-varying ALS needs lags ≥ 1, got {lags}")
    if m <= burn_in + lags:
        raise ValueError(f"the time-varying ALS needs more than burn_in + lags = {burn_in + lags} samples, got {m}")
    qv0, _, r0 = flexrobot.default_noise(robot, data.ts)
    f = flexrobot.Filter(robot, kind="ekf", scheme=scheme, ts=data.ts, noise="torque", Qv=guess * qv0, R=guess * r0)
    x0, p0 = f.prior(data)
    est = f.run(data, x0, p0, store_covariance=True)
    e = est.innovation
    model = _core.DiscreteModel(robot, scheme, data.ts, 1)
    # the linearisations along the trajectory, one batched call each
    _, a, g = model.step_jacobians(est.x, data.u)  # at x̂_{k|k}
    x_prior = np.vstack([x0[None, :], model.step(est.x[:-1], data.u[:-1])])
    _, c = robot.measurement_jacobian(x_prior, data.u)  # at x̂_{k|k-1}
    q_filter = np.einsum("kij,jl,kml->kim", g, guess * qv0, g)
    p_prior = np.empty_like(est.p)
    p_prior[0] = p0
    p_prior[1:] = np.einsum("kij,kjl,kml->kim", a[:-1], est.p[:-1], a[:-1]) + q_filter[:-1]
    s_cov = np.einsum("kij,kjl,kml->kim", c, p_prior, c) + guess * r0
    pct = np.einsum("kij,klj->kil", p_prior, c)  # P Cᵀ
    gain = np.linalg.solve(s_cov, pct.transpose(0, 2, 1)).transpose(0, 2, 1)  # P Cᵀ S⁻¹ (S symmetric)
    abar = a - np.einsum("kij,kjl,klm->kim", a, gain, c)
    al = np.einsum("kij,kjl->kil", a, gain)
    nt = nw + nz
    basis_r = np.zeros((nt, nz, nz))
    for i in range(nz):
        basis_r[nw + i, i, i] = 1.0
    # P_k for every basis element θ_i = 1, from P = 0 (the start is forgotten by burn-in)
    p = np.zeros((nt, nx, nx))
    c0 = np.empty((m, nt, nz, nz))  # E[e_k e_kᵀ] per unit θ_i
    cross = np.empty((m, nt, nx, nz))  # Ā_k P_k C_kᵀ − A_k L_k R per unit θ_i
    for k in range(m):
        c0[k] = np.einsum("ij,tjl,ml->tim", c[k], p, c[k]) + basis_r
        cross[k] = np.einsum("ij,tjl,ml->tim", abar[k], p, c[k]) - np.einsum("ij,tjl->til", al[k], basis_r)
        gq = np.zeros((nt, nx, nx))
        gq[:nw] = np.einsum("ji,li->ijl", g[k], g[k])  # G_k e_i e_iᵀ G_kᵀ
        p = np.einsum("ij,tjl,ml->tim", abar[k], p, abar[k]) + gq + np.einsum("ij,tjl,ml->tim", al[k], basis_r, al[k])
    # rows scaled so that encoder and accelerometer residuals weigh alike
    sc = 1.0 / np.sqrt(np.diag(r0))
    es = e * sc[None, :]
    outer = sc[None, None, :, None] * sc[None, None, None, :]
    ks = np.arange(burn_in, m - lags + 1)
    hmat, gvec, dd = np.zeros((nt, nt)), np.zeros(nt), 0.0
    z = cross[ks]
    for j in range(lags):
        mod = (c0[ks] if j == 0 else np.einsum("kij,ktjl->ktil", c[ks + j], z)) * outer
        dat = (es[ks + j][:, :, None] * es[ks][:, None, :]).reshape(len(ks), -1)
        mm = mod.reshape(len(ks), nt, -1)
        hmat += np.einsum("kta,ksa->ts", mm, mm)
        gvec += np.einsum("kta,ka->t", mm, dat)
        dd += float(np.sum(dat**2))
        if j > 0:
            z = np.einsum("kij,ktjl->ktil", abar[ks + j], z)
    # unknowns scaled to MODEL.md's values; rank test; least squares on θ ≥ 0
    scale = np.concatenate([np.diag(qv0), np.diag(r0)])
    hs = hmat * scale[:, None] * scale[None, :]
    gs = gvec * scale
    ev = np.linalg.eigvalsh(hs)
    if ev[0] <= 1e-12 * ev[-1]:
        rank = int(np.sum(ev > 1e-12 * ev[-1]))
        raise ValueError(f"the time-varying ALS normal matrix has rank {rank} of {nt} unknowns")
    penalty = np.concatenate([np.full(nw, trace_penalty), np.zeros(nz)]) * scale
    phi = np.asarray(_core.box_qp(hs, list(-gs + 0.5 * penalty), [0.0] * nt, [float("inf")] * nt))
    theta = phi * scale
    residual = float(max(dd - 2 * gs @ phi + phi @ hs @ phi, 0.0))
    return np.diag(theta[:nw]), np.diag(theta[nw:]), residual, np.sqrt(np.maximum(ev, 0.0))[::-1], len(ks)


@pytest.mark.parametrize("scenario, seed, samples", [("sim1", 3, 2500), ("sim2", 5, 2500)])
def test_rust_time_varying_als_equals_the_numpy_reference(scenario, seed, samples):
    robot = flexrobot.Robot.nominal()
    data = flexrobot.simulate(scenario, seed=seed).slice(0, samples)
    lags, burn_in, guess = 15, 200, 10.0
    qv, r, residual, sv, n = numpy_als_time_varying(data, "rk4", robot, lags, burn_in, guess, 0.0)
    out = flexrobot.als(data, scheme="rk4", robot=robot, lags=lags, burn_in=burn_in, guess=guess)
    assert out.samples == n
    # the same normal equations to round-off; the box QP (Clarabel) stops within its
    # tolerance, so entries agree to 1e-6 relative (seen: 1e-11 on Qv, 1e-7 on the small
    # accelerometer R entries) and those at the bound θ ≥ 0 (≈ 0) to 1e-9 of the largest
    for mine, theirs in [(out.Qv, qv), (out.R, r)]:
        d_mine, d_theirs = np.diag(mine), np.diag(theirs)
        big = d_theirs > 1e-6 * d_theirs.max()
        np.testing.assert_allclose(d_mine[big], d_theirs[big], rtol=1e-6)
        assert np.all(np.abs(d_mine[~big] - d_theirs[~big]) <= 1e-9 * d_theirs.max())
    np.testing.assert_allclose(out.singular_values, sv, rtol=1e-9)
    assert abs(out.residual - residual) <= 1e-9 * max(residual, 1.0)
