"""Active damping of the cable-motor mode from the tension sensors.

The PD alone cannot damp the platform on its cables (eq. D1: a joint stiffer than the cable
caps the loss factor at k / (2 sqrt(a (k + a))), a damping ratio of ~0.06 on CoGiRo). Each
motor's reference yields to its cable's measured tension in a band and its speed is damped
about the desired one (eq. D2):

    delta q_i = (r_i / K_p,i) G(s) t_i,   delta tau_i = k_v (q_dot_d,i - q_dot_i),
    G(s) = [-a_t s / (s + w_l) + b s] w_f^2 / (s^2 + sqrt(2) w_f s + w_f^2);

sampled by a zero-order hold, output one period late (eq. D3); drum-side readings divided by
the believed capstan ratio exp(mu beta sigma) first (eq. D4). Moved through the reference, the
yield is no error to the controller's PD, tension distribution or adaptation.
Derivation, design and measurements: docs/studies/damping.md; `vibration.sampled_loop` closes
the law around the linearised robot. The kernel follows the conventions of `_kernels`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _kernels, vibration
from ._kernels import _jit
from .layouts import (CAPSTAN_MU, CAPSTAN_W, COL_A, COL_B, COL_DAMPING_CAPSTAN, COL_DAMPING_KP, COL_R, D_FILTER,
                      D_MODEL_TENSIONS, D_SHIFT, D_STARTED, D_TORQUE, DR_POSE_D, DR_Q_D, DR_QDOT, DR_QDOT_D,
                      DR_TENSIONS, DS_AT_DRUM, DS_SLIDING_SPEED, DS_SPEED_GAIN, DS_UNEXPLAINED)

#: The damping ratio of eq. D2's low-pass (second-order Butterworth).
LOW_PASS_DAMPING = 1.0 / math.sqrt(2.0)


@dataclasses.dataclass(frozen=True)
class TensionFeedback:
    """The gains of eq. D2: ``tension_gain`` a_t [-], ``high_pass`` f_l [Hz], ``rate_gain`` b
    [s], ``bandwidth`` f_f [Hz] of the low-pass, ``speed_gain`` k_v [N m s/rad]."""

    tension_gain: float
    high_pass: float
    rate_gain: float
    bandwidth: float
    speed_gain: float

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of G(s) (eq. D2), highest power first."""
        wl, wf = 2.0 * math.pi * self.high_pass, 2.0 * math.pi * self.bandwidth
        yield_part = np.array([-self.tension_gain, 0.0])
        rate_part = np.polymul([self.rate_gain, 0.0], [1.0, wl])
        numerator = np.polyadd(yield_part, rate_part) * wf * wf
        denominator = np.polymul([1.0, wl], [1.0, 2.0 * LOW_PASS_DAMPING * wf, wf * wf])
        return numerator, denominator

    def continuous(self) -> tuple:
        """(A_c, B_c, C_c, D_c) of G(s) in controllable canonical form."""
        numerator, denominator = self.transfer()
        numerator, denominator = numerator / denominator[0], denominator / denominator[0]
        n = denominator.size - 1
        numerator = np.r_[np.zeros(n + 1 - numerator.size), numerator]
        d = numerator[0]
        a = np.zeros((n, n))
        a[0, :] = -denominator[1:]
        a[1:, :-1] = np.eye(n - 1)
        b = np.zeros((n, 1))
        b[0, 0] = 1.0
        return a, b, (numerator[1:] - d * denominator[1:])[None, :], np.array([[d]])

    def discrete(self, period: float) -> tuple:
        """(A_f, B_f, C_f, D_f) of eq. D3: G sampled by a zero-order hold at ``period``."""
        a, b, c, d = self.continuous()
        phi, gamma = vibration.zero_order_hold(a, b, period)
        return phi, gamma, c, d

    def packed(self, period: float) -> np.ndarray:
        """[[A_f, B_f], [C_f, D_f]], (n_f + 1) square: the ``filt`` of `tension_damping_into`."""
        a, b, c, d = self.discrete(period)
        return np.ascontiguousarray(np.block([[a, b], [c, d]]))

    def rest_state(self, period: float, tensions) -> np.ndarray:
        """The filter state f = (I - A_f)^-1 B_f t of each cable at rest under ``tensions``
        (m x n_f, one row a cable): where eq. D3 starts, so that nothing moves at t = 0."""
        a, b, _, _ = self.discrete(period)
        unit = np.linalg.solve(np.eye(a.shape[0]) - a, b[:, 0])
        return np.outer(np.asarray(tensions, dtype=float), unit)


@_jit
def tension_damping_into(filt, cables, settings, inputs, rows, u, s, shifted):
    """One sample of eq. D3-D4 for every cable, in place on a controller's stacked state ``s``
    (parts at ``rows`` = [delta tau (m), delta q (m), f (m n_f, one cable's n_f after the
    other)]) from its stacked input ``u`` (parts at ``inputs``: measured tensions, motor speeds,
    desired motor speeds, desired pose, desired motor angles), after writing into ``shifted``
    the input the controller's law then reads: ``u`` with the held delta q added to its desired
    motor angles (the reference shift of eq. D2, one period late as eq. D3 holds it).
    ``filt`` = `TensionFeedback.packed`; ``cables`` (m, `layouts.DAMPING_CABLES`: r, K_p, the
    believed capstan); ``settings`` per `layouts.DAMPING_SETTINGS`. With the unexplained tension
    (eq. D9) the filter reads each tension less the stretch-aware law's model tension t_m of
    the sample before (at ``rows[D_MODEL_TENSIONS]`` of ``s``; 0 until the law's started flag
    at ``rows[D_STARTED]``)."""
    m = cables.shape[0]
    nf = filt.shape[0] - 1
    t0, v0, d0 = inputs[DR_TENSIONS], inputs[DR_QDOT], inputs[DR_QDOT_D]
    p0, qd0 = inputs[DR_POSE_D], inputs[DR_Q_D]
    w0, q0, f0 = rows[D_TORQUE], rows[D_SHIFT], rows[D_FILTER]
    for k in range(u.shape[0]):
        shifted[k] = u[k]
    for i in range(m):
        shifted[qd0 + i] += s[q0 + i]
    r = cables[:, COL_R]
    y = np.empty(m)
    for i in range(m):
        y[i] = u[t0 + i]
    if settings[DS_AT_DRUM] > 0.0:
        Q = np.empty((3, 3))
        _kernels.rotation_into(u[p0 + 3:p0 + 6], Q)
        _, _, unit, _ = _kernels.cable_geometry(cables[:, COL_B:COL_B + 3], cables[:, COL_A:COL_A + 3],
                                                u[p0:p0 + 3], Q)
        ratio, slope = np.empty(m), np.empty(m)
        winch = COL_DAMPING_CAPSTAN + CAPSTAN_W
        _kernels.capstan_into(cables[:, winch:winch + 3], cables[:, COL_DAMPING_CAPSTAN + CAPSTAN_MU], r,
                              settings[DS_SLIDING_SPEED], unit, u[v0:v0 + m],
                              ratio, slope)
        for i in range(m):
            y[i] /= ratio[i]
    if settings[DS_UNEXPLAINED] > 0.0:      # eq. D9: what the model tensions leave unexplained
        started = s[rows[D_STARTED]] != 0.0
        for i in range(m):
            y[i] = y[i] - s[rows[D_MODEL_TENSIONS] + i] if started else 0.0
    old = np.empty(nf)
    for i in range(m):
        base = f0 + i * nf
        for j in range(nf):
            old[j] = s[base + j]
        out = filt[nf, nf] * y[i]
        for j in range(nf):
            out += filt[nf, j] * old[j]
        for j in range(nf):
            acc = filt[j, nf] * y[i]
            for col in range(nf):
                acc += filt[j, col] * old[col]
            s[base + j] = acc
        s[q0 + i] = r[i] / cables[i, COL_DAMPING_KP] * out
        s[w0 + i] = settings[DS_SPEED_GAIN] * (u[d0 + i] - u[v0 + i])
