"""Compiled kernels of composite adaptation (`prediction_error`, `systems.composite`).

The prediction error of the filtered dynamics, from the cable-tension sensors, and the fused
per-sample update of `systems.composite.DualSpaceCompositeAdaptive`. Same conventions as
`cdpr_drake._kernels` (float64 C-contiguous arrays, outputs written into the caller's arrays,
no BLAS), whose kernels these compose: the regressors, the wrench matrix, the adaptive law and
the projection are implemented there once.

The prediction state is read through ``zrows``, the first row of each part of
`layouts.PREDICTION_FIELDS` in the vector ``z`` that holds it (`layouts.Layout.offsets`): the
controller's whole stacked state. Each kernel loads (or compiles) at its first call, as those of
`_kernels` (a run calls them before its timer: `experiment.simulation.load_kernels`).
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import (STRETCH_ON, STRETCH_PAYLOAD, STRETCH_REFERENCE, _jit, _part, adaptive_finish_into,
                       adaptive_sample_into, add_winch_inertia_into, friction_row, low_pass, mat_vec_into,
                       platform_regressor_into, theta_row, wrap_angle, wrench_matrix_into)
from .layouts import (AS_GRAVITY, AS_MU, AS_PERIOD, COL_A, COL_B, COL_INV_R, COL_R, CP_COMPENSATE, CP_SIGN,
                      CP_SLIDING_SPEED, CS_BETA, CS_KAPPA, CS_MOTOR_INERTIA, CS_RATE, CTRL_ESTIMATES,
                      CTRL_FEEDFORWARD, CTRL_POSE, CTRL_POSE_BEFORE, CTRL_WRENCH, MEASURED_QDOT,
                      MEASURED_QDOT_D, MEASURED_TENSIONS, Z_CAPSTAN_REGRESSOR, Z_CAPSTAN_WRENCH, Z_ERROR,
                      Z_FEEDFORWARD_BEFORE, Z_FILTERED_FRICTION_REGRESSOR, Z_FILTERED_MOTOR_WRENCH,
                      Z_FILTERED_REGRESSOR, Z_FILTERED_TWIST, Z_FILTERED_WRENCH, Z_QDOT_BEFORE, Z_STARTED,
                      Z_TWIST_BEFORE, Z_WRENCH_BEFORE, TH_BODY, TH_CAPSTAN, TH_DRY, TH_VISCOUS)

#: The sign s of the capstan settings (`layouts.CAPSTAN_SETTINGS`) of the kernels below: where
#: the tension sensors sit (docs/theory/prediction_error.md, (P10)-(P12)); 0: the drawing-point
#: friction is not estimated.
CAPSTAN_OFF, CAPSTAN_DRUM, CAPSTAN_PLATFORM = 0.0, -1.0, 1.0


@_jit
def capstan_wrench_into(W, winch_directions, inv_r, v0, sign, mu, qdot, tensions, loss, g, dg):
    """The capstan term of the prediction (docs/theory/prediction_error.md, (P10)-(P12)) at the
    wrench matrix W (6 x m, its top rows the unit vectors from each B_i toward A_i): per cable the wrap
    angle beta_i = pi - acos(w_i . u_i) (u_i = -W[0:3, i], from A_i toward B_i;
    `_kernels.wrap_angle`, the plant's), the smooth sign sigma_i = tanh(r_i q_dot_i / v0) and
    x_i = beta_i sigma_i, then

        loss_i = s (exp(s mu x_i) - 1) t_meas,i,      g = W loss,
        dg / dmu = W (x_i exp(s mu x_i) t_meas,i),

    s = ``sign``: -1 with the sensors at the drum (the platform gets t = t_meas e^(-mu x)),
    +1 at the platform (the winch works against t_drum = t_meas e^(mu x)). Writes ``loss`` (m),
    ``g`` and ``dg`` (6)."""
    m = tensions.shape[0]
    for k in range(6):
        g[k] = 0.0
        dg[k] = 0.0
    for i in range(m):
        x = wrap_angle(winch_directions[i, 0], winch_directions[i, 1], winch_directions[i, 2],
                       -W[0, i], -W[1, i], -W[2, i]) * math.tanh(qdot[i] / (inv_r[i] * v0))
        e = math.exp(sign * mu * x)
        loss[i] = sign * (e - 1.0) * tensions[i]
        slope = x * e * tensions[i]
        for k in range(6):
            g[k] += W[k, i] * loss[i]
            dg[k] += W[k, i] * slope


@_jit
def prediction_step_into(z, zrows, wrench_matrices, sample, held, theta, inv_r, settings, composite, capstan, phi,
                         payload):
    """One sample of the prediction errors of composite adaptation, in place on the prediction
    state ``z``; ``phi`` (2m + 10) receives Y_f^T epsilon ((P9) of docs/theory/prediction_error.md).

    Platform (eq. 6, 21), over the plant step that ended at this sample:
        W(x_{k-1}) t_k = Y_x(x_dot_{k-1}, x_ddot) theta_x,  x_ddot = (x_dot_k - x_dot_{k-1}) / T;
    filtered: H[x_ddot]_k = ``rate`` (x_dot_k - H[x_dot]_{k-1}) (``rate`` = (1 - beta) / T,
    -> a as T -> 0: no acceleration is differentiated), Y_f = Y_acc(H[x_ddot]) + H[Y_x(x_dot,
    0) incl. gravity], eps_x = H[W t] - Y_f theta_x.
    Winch (eq. 10, 15-16), projected by P = W(x_{k-2}) R^-1, the W the tension distribution
    used for the torques of that step, so P tau_m = f_{k-2} + P tau_ff,k-2 (W t_TD = f):
        u = f_{k-2} + P (tau_ff,k-2 - I_m (q_dot_k - q_dot_{k-1}) / T) - W(x_{k-2}) t_k
          = P Y_q(q_dot_k) theta_q,   eps_q = H[u] - H[P Y_q] theta_q.
    ``wrench_matrices`` = (W(x_{k-1}), W(x_{k-2})) (6 x m each); ``sample`` = (t_k, x_dot_k, q_dot_k);
    ``held`` = the controller's held outputs (f_{k-1}, tau_ff,k-1), kept for the next sample.
    ``theta`` = [theta_q (2m); theta_x (10)]; ``inv_r`` = 1/r; ``settings``
    (`layouts.ADAPTIVE_SETTINGS`) mu, g and T, ``composite`` (`layouts.composite_settings`) beta,
    the rate and I_m. Writes eps = [eps_q; eps_x] (12) into z.

    ``payload`` = (known, theta_p,x): with the payload schedule known (theta_p,x, eq. S9 of
    `stretch`) the platform's equation carries theta_x + theta_p,x, theta_p,x changing as fast as
    the transfer: its share is filtered with the tensions it explains, not after them (eq. S12):
        eps_x = H[W t - Y_x(x_dot, 0) theta_p,x] - Y_f theta_x - Y_acc(H[x_ddot]) theta_p,x.

    With the drawing-point friction estimated (``capstan`` = (`layouts.CAPSTAN_SETTINGS`, the
    unit w_i toward each winch (m x 3), the first rows of `layouts.CAPSTAN_FIELDS` in z), its
    sign s != 0; theta has the estimate mu as its entry 2m + 10), the equation the sensors
    leave inexact gets the capstan term (`capstan_wrench_into`, at the W of that equation,
    with q_dot_k): s = -1 (drum) eps_x -= H[g], s = +1 (platform) eps_q -= H[g], and
    phi[2m + 10] = H[dg / dmu]^T eps of those rows.
    """
    W_platform, W_drive = wrench_matrices
    tensions, twist, qdot = sample
    wrench_held, feedforward_held = held
    capstan_settings, winch_directions, crows = capstan
    known, payload_x = payload
    m = tensions.shape[0]
    motor_inertia = composite[CS_MOTOR_INERTIA:CS_MOTOR_INERTIA + m]
    mu, gravity, dt = settings[AS_MU], settings[AS_GRAVITY], settings[AS_PERIOD]
    beta, rate = composite[CS_BETA], composite[CS_RATE]
    started = z[zrows[Z_STARTED]] != 0.0
    tb, qb, wb, fb = zrows[Z_TWIST_BEFORE], zrows[Z_QDOT_BEFORE], zrows[Z_WRENCH_BEFORE], zrows[Z_FEEDFORWARD_BEFORE]
    ft, fy, fw = zrows[Z_FILTERED_TWIST], zrows[Z_FILTERED_REGRESSOR], zrows[Z_FILTERED_WRENCH]
    fu, fp, ze = zrows[Z_FILTERED_MOTOR_WRENCH], zrows[Z_FILTERED_FRICTION_REGRESSOR], zrows[Z_ERROR]
    if not started:  # at rest before the first sample: the last sample's values are these
        for k in range(6):
            z[tb + k] = twist[k]
            z[wb + k] = wrench_held[k]
            z[ft + k] = twist[k]
        for i in range(m):
            z[qb + i] = qdot[i]
            z[fb + i] = feedforward_held[i]
    # platform part
    accel = np.empty(6)
    for k in range(6):
        accel[k] = rate * (twist[k] - z[ft + k])
        z[ft + k] = low_pass(z[ft + k], twist[k], beta, started)
    Y = np.empty((6, 10))
    platform_regressor_into(z[tb:tb + 6].copy(), np.zeros(6), z[tb:tb + 6].copy(), gravity, Y)
    Ya = np.empty((6, 10))
    platform_regressor_into(np.zeros(6), accel, np.zeros(6), 0.0, Ya)
    eps = z[ze:ze + 12]
    body = theta_row(TH_BODY, m)
    for k in range(6):
        wt = 0.0
        for i in range(m):
            wt += W_platform[k, i] * tensions[i]
        predicted = 0.0
        if known:
            for j in range(10):
                wt -= Y[k, j] * payload_x[j]
                predicted += Ya[k, j] * payload_x[j]
        z[fw + k] = low_pass(z[fw + k], wt, beta, started)
        for j in range(10):
            z[fy + 10 * k + j] = low_pass(z[fy + 10 * k + j], Y[k, j], beta, started)
            Ya[k, j] += z[fy + 10 * k + j]
            predicted += Ya[k, j] * theta[body + j]
        eps[6 + k] = z[fw + k] - predicted
    # winch part
    drive = np.empty(m)
    for i in range(m):
        qdd = (qdot[i] - z[qb + i]) / dt
        drive[i] = inv_r[i] * (z[fb + i] - motor_inertia[i] * qdd)
    n = 2 * m   # Y_q's columns
    dry_rows, viscous_rows = theta_row(TH_DRY, m), theta_row(TH_VISCOUS, m)
    for k in range(6):
        u = z[wb + k]
        for i in range(m):
            u += W_drive[k, i] * (drive[i] - tensions[i])
        z[fu + k] = low_pass(z[fu + k], u, beta, started)
        predicted = 0.0
        for i in range(m):
            p = W_drive[k, i] * inv_r[i]
            dry = fp + n * k + i
            viscous = dry + m
            z[dry] = low_pass(z[dry], p * math.tanh(mu * qdot[i]), beta, started)
            z[viscous] = low_pass(z[viscous], p * qdot[i], beta, started)
            predicted += z[dry] * theta[dry_rows + i] + z[viscous] * theta[viscous_rows + i]
        eps[k] = z[fu + k] - predicted
    # the capstan column, in the rows of the equation the sensors leave inexact
    side = capstan_settings[CP_SIGN]
    if side != CAPSTAN_OFF:
        W_capstan = W_platform if side == CAPSTAN_DRUM else W_drive
        first = 6 if side == CAPSTAN_DRUM else 0
        loss, g, dg = np.empty(m), np.empty(6), np.empty(6)
        capstan_wrench_into(W_capstan, winch_directions, inv_r, capstan_settings[CP_SLIDING_SPEED], side,
                            theta[theta_row(TH_CAPSTAN, m)], qdot, tensions, loss, g, dg)
        cw, cr = crows[Z_CAPSTAN_WRENCH], crows[Z_CAPSTAN_REGRESSOR]
        acc = 0.0
        for k in range(6):
            z[cw + k] = low_pass(z[cw + k], g[k], beta, started)
            z[cr + k] = low_pass(z[cr + k], dg[k], beta, started)
            eps[first + k] -= z[cw + k]
            acc += z[cr + k] * eps[first + k]
        phi[theta_row(TH_CAPSTAN, m)] = acc
    # phi = Y_f^T eps, block diagonal: [H[P Y_q]^T eps_q; Y_f,x^T eps_x]
    for j in range(n):
        acc = 0.0
        for k in range(6):
            acc += z[fp + n * k + j] * eps[k]
        phi[friction_row(j, m)] = acc
    for j in range(10):
        acc = 0.0
        for k in range(6):
            acc += Ya[k, j] * eps[6 + k]
        phi[body + j] = acc
    # this sample's values, the next sample's "before"
    for k in range(6):
        z[tb + k] = twist[k]
        z[wb + k] = wrench_held[k]
    for i in range(m):
        z[qb + i] = qdot[i]
        z[fb + i] = feedforward_held[i]
    z[zrows[Z_STARTED]] = 1.0


@_jit
def composite_update_into(cables, fk, inputs, rows, zrows, bounds, settings, composite, capstan, belief,
                          measured, state):
    """One sample of `DualSpaceCompositeAdaptive`, in place on its stacked discrete state:
    `_kernels.adaptive_sample_into` (the adaptive law, phi = Y^T s), `prediction_step_into`
    (Y_f^T eps), then `_kernels.adaptive_finish_into` along phi + kappa Y_f^T eps (the
    projected step, tau_ff and f = f_PD + f_ff).

    ``inputs``: offsets of `layouts.COMPOSITE_INPUT_FIELDS` in ``measured``; ``rows``, ``zrows``:
    of `layouts.ADAPTIVE_FIELDS` and `layouts.PREDICTION_FIELDS` in the state; ``bounds``,
    ``settings`` as `_kernels.adaptive_update_into`; ``composite`` per `layouts.composite_settings`;
    ``capstan`` as `prediction_step_into`'s (the estimate mu, when
    there is one, is the last of the 2m + 11 estimates: its tracking direction is 0); with
    its ``compensate`` on the motors also pay the loss, tau_ff += R loss (`capstan_wrench_into`
    with mu_hat, at the pose estimate x_k, the desired speeds q_dot_d and the latest readings).
    ``belief``: the stretch model (`_kernels.adaptive_sample_into`; on,
    ``inputs`` are offsets of `layouts.STRETCH_INPUT_FIELDS`), fed the platform-side tensions:
    the readings, less the capstan loss at mu_hat and W(x_{k-1}) with the sensors at the drum;
    with its reference side on, the prediction's twist is the platform's, -J^+ R (q_dot - D_dot / r)
    (eq. S13 of `stretch`: the motors' speeds less the stretch rate they wind in).
    With a believed winch inertia (``belief[4]``) tau_ff also gets I_m q_ddot_d (`_kernels.add_winch_inertia_into`;
    the prediction's winch part subtracts the plant's I_m times the measured acceleration from
    the held tau_ff, so it stays the motor torque's whole).
    Returns 0, or 1 (``state`` unchanged) when theta, phi or the tensions are not finite or
    J^T J is singular: the caller then raises."""
    m = cables.shape[0]
    n = bounds.shape[1]
    stretch = belief[1]
    capstan_settings, winch_directions, _ = capstan
    s = state.copy()   # written back only on success
    # the held poses x_{k-1}, x_{k-2} and outputs, before the sample advances them
    W_platform = np.empty((6, m))
    W_drive = np.empty((6, m))
    wrench_matrix_into(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3], _part(s, rows, CTRL_POSE, 6).copy(), W_platform)
    wrench_matrix_into(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3], _part(s, rows, CTRL_POSE_BEFORE, 6).copy(), W_drive)
    wrench_held = _part(s, rows, CTRL_WRENCH, 6).copy()
    feedforward_held = _part(s, rows, CTRL_FEEDFORWARD, m).copy()
    f_ff = np.empty(6)
    tau_ff = np.empty(m)
    phi = np.empty(n)
    tensions = np.zeros(m)
    if stretch[STRETCH_ON] != 0.0:
        tensions = _part(measured, inputs, MEASURED_TENSIONS, m).copy()
        if capstan_settings[CP_SIGN] == CAPSTAN_DRUM:   # t = t_meas - loss, loss = t_meas (1 - e^(-mu x))
            loss, g, dg = np.empty(m), np.empty(6), np.empty(6)
            capstan_wrench_into(W_platform, winch_directions, cables[:, COL_INV_R],
                                capstan_settings[CP_SLIDING_SPEED], capstan_settings[CP_SIGN],
                                _part(s, rows, CTRL_ESTIMATES, n)[theta_row(TH_CAPSTAN, m)],
                                _part(measured, inputs, MEASURED_QDOT, m).copy(), tensions.copy(), loss, g, dg)
            for i in range(m):
                tensions[i] -= loss[i]
    payload_x = np.zeros(10)
    jac, e_q, edot_q, to_x, ok = adaptive_sample_into(cables, fk, inputs, rows, settings, measured, s,
                                                      f_ff, tau_ff, phi, belief, (tensions, payload_x))
    if not ok:
        return 1
    if n > theta_row(TH_CAPSTAN, m):   # mu's tracking direction: 0
        phi[theta_row(TH_CAPSTAN, m)] = 0.0
    qdot = _part(measured, inputs, MEASURED_QDOT, m).copy()
    twist = np.empty(6)
    if stretch[STRETCH_ON] != 0.0 and stretch[STRETCH_REFERENCE] != 0.0:
        # eq. S13: the platform's twist, the motors' less the stretch they wind in
        winding = np.empty(m)
        desired_speeds = _part(measured, inputs, MEASURED_QDOT_D, m)
        for i in range(m):
            winding[i] = desired_speeds[i] - edot_q[i]
        mat_vec_into(to_x, winding, twist)
    else:
        mat_vec_into(to_x, qdot, twist)   # x_dot = -J^+ R q_dot, as the adaptive law computes it
    theta = _part(s, rows, CTRL_ESTIMATES, n)
    phi_c = np.empty(n)
    prediction_step_into(s, zrows, (W_platform, W_drive), (_part(measured, inputs, MEASURED_TENSIONS, m).copy(),
                                                           twist, qdot),
                         (wrench_held, feedforward_held), theta, cables[:, COL_INV_R], settings, composite, capstan,
                         phi_c, (stretch[STRETCH_PAYLOAD] != 0.0, payload_x))
    for j in range(n):
        phi[j] += composite[CS_KAPPA] * phi_c[j]
    # the motors pay the loss
    if capstan_settings[CP_SIGN] != CAPSTAN_OFF and capstan_settings[CP_COMPENSATE] != 0.0:
        W_now = np.empty((6, m))
        for i in range(m):
            for k in range(6):
                W_now[k, i] = -jac[i, k]
        loss, g, dg = np.empty(m), np.empty(6), np.empty(6)
        capstan_wrench_into(W_now, winch_directions, cables[:, COL_INV_R], capstan_settings[CP_SLIDING_SPEED],
                            capstan_settings[CP_SIGN], theta[theta_row(TH_CAPSTAN, m)], _part(measured, inputs, MEASURED_QDOT_D, m).copy(),
                            _part(measured, inputs, MEASURED_TENSIONS, m).copy(), loss, g, dg)
        for i in range(m):
            tau_ff[i] += cables[i, COL_R] * loss[i]
    add_winch_inertia_into(cables, belief[4], inputs, measured, tau_ff)
    if adaptive_finish_into(cables, jac, e_q, edot_q, f_ff, tau_ff, phi, bounds, settings, rows, s) != 0:
        return 1
    state[:] = s
    return 0
