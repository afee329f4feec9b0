"""DualSpaceAdaptive: the dual-space adaptive controller of Fig. 4 (eq. 14-32)."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _kernels, dynamics, kinematics, layouts, projection
from ..model import CdprModel
from .controller import CONTROL_PERIOD, CdprController, PdGains
from .feedforward import NominalDynamics

#: The two readings of s_x (see `AdaptiveGains.s_x_form`).
S_X_FORMS = ("as_printed", "unit_consistent")


@dataclasses.dataclass(frozen=True)
class AdaptiveGains:
    """Adaptation settings, defaults from Table II (for m = 8 cables).

    The 26 estimates are theta = [theta_q (2m); theta_x (10)], theta_q = [f_s1..f_sm,
    f_v1..f_vm] (eq. 17) and theta_x = [m, mu, mv, mw, h_xx, h_yy, h_zz, h_xy, h_xz, h_yz]
    (eq. 23, base frame). Table II's vectors map onto them in that order:
    Gamma_q = {0.5 (x m, dry), 1e-4 (x m, viscous)}, a_q = 0, b_q = {5 (x m, dry [N m]),
    0.03 (x m, viscous [N m s/rad])}; Gamma_x = {120 (m), 10, 10, 10 (m d), 1e3 (x 6, H)},
    a_x = {0, -250, -250, -250, -150 (x 6)}, b_x = {600, 250, 250, 50, 150 (x 6)}.
    A scalar entry is broadcast over its group.

    ``s_x_form``: the text writes s_x = J^+ s_q ("as_printed"); the unit-consistent reading is
    s_x = J^+ R s_q ("unit_consistent", since e_x = J^+ R e_q, Section V-B). With the winding
    sign of eq. 1 both carry a minus sign here. They differ by 1/r ~ 44 in effective Gamma_x.
    The default is the unit-consistent form: with Table II's gains it reproduces the paper's
    Fig. 9-10 behaviour (the error rises at the pick while the mass estimate climbs over ~2 s),
    whereas the printed form adapts ~44x faster and overshoots (see the README's Table I).
    """

    gamma_dry: float = 0.5
    gamma_viscous: float = 1e-4
    gamma_x: tuple = (120.0, 10.0, 10.0, 10.0, 1e3, 1e3, 1e3, 1e3, 1e3, 1e3)
    dry_bounds: tuple = (0.0, 5.0)
    viscous_bounds: tuple = (0.0, 0.03)
    lower_x: tuple = (0.0, -250.0, -250.0, -250.0, -150.0, -150.0, -150.0, -150.0, -150.0, -150.0)
    upper_x: tuple = (600.0, 250.0, 250.0, 50.0, 150.0, 150.0, 150.0, 150.0, 150.0, 150.0)
    lambda0: float = 10.0
    delta_q: float = 0.001
    delta_x: float = 0.1
    s_x_form: str = "unit_consistent"

    def vectors(self, m: int):
        """(gamma, lower, upper, delta) as 2m + 10 vectors in the order of the estimates."""
        if self.s_x_form not in S_X_FORMS:
            raise ValueError(f"s_x_form: {self.s_x_form!r} given; one of {S_X_FORMS} allowed")
        ones = np.ones(m)
        for name, shape in (("gamma_x", (10,)), ("lower_x", (10,)), ("upper_x", (10,)),
                            ("dry_bounds", (2,)), ("viscous_bounds", (2,)), ("gamma_dry", ()),
                            ("gamma_viscous", ()), ("lambda0", ()), ("delta_q", ()), ("delta_x", ())):
            value = getattr(self, name)
            if np.shape(value) != shape or not np.all(np.isfinite(np.asarray(value, dtype=float))):
                raise ValueError(f"{name}: {value!r} given; {shape[0] if shape else 1} finite value(s) required")
        if not (self.delta_q > 0 and self.delta_x > 0):
            raise ValueError(f"delta_q, delta_x: {self.delta_q!r}, {self.delta_x!r} given; "
                             "positive boundary-layer widths required")
        gamma = np.concatenate((self.gamma_dry * ones, self.gamma_viscous * ones, self.gamma_x))
        lower = np.concatenate((self.dry_bounds[0] * ones, self.viscous_bounds[0] * ones, self.lower_x))
        upper = np.concatenate((self.dry_bounds[1] * ones, self.viscous_bounds[1] * ones, self.upper_x))
        delta = np.concatenate((self.delta_q * np.ones(2 * m), self.delta_x * np.ones(10)))
        if np.any(gamma < 0) or np.any(lower > upper) or self.lambda0 <= 0:
            raise ValueError("adaptive gains: gammas >= 0, lower <= upper and lambda0 > 0 required "
                             f"(gamma {gamma.tolist()}, lambda0 {self.lambda0})")
        return gamma, lower, upper, delta


class DualSpaceAdaptive(CdprController):
    """Fig. 4, eq. 14-32: the feedforward terms of Fig. 3 with 26 parameters estimated online.

    Reference velocities q_dot_r = q_dot_d + lambda e_q, lambda = lambda0 / (1 + ||e_q||)
    (eq. 18), x_dot_r = x_dot_d + lambda e_x, x_ddot_r = x_ddot_d + lambda e_x_dot (eq. 30) with
    e_x = -J^+ R e_q; tau_ff = Y_q(q_dot_r) theta_q (eq. 18), f_ff = Y_x(x_dot, x_ddot_r, x_dot_r)
    theta_x (eq. 30). Updates theta_dot = Gamma phi through Khalil's smooth projection
    (eq. 19, 31) with phi_q = +Y_q^T s_q, phi_x = +Y_x^T s_x: with e = desired - actual, this
    sign reduces the error (the printed minus fits the opposite error convention).
    Extra output port ``parameter_estimates`` (2m + 10).
    """

    def __init__(self, model: CdprModel, nominal: NominalDynamics, *,
                 adaptation: AdaptiveGains = AdaptiveGains(), gains: PdGains = PdGains(),
                 period: float = CONTROL_PERIOD, initial_pose=None, name: str = "controller"):
        self.nominal = nominal
        self.adaptation = adaptation
        m = model.num_cables
        self._gamma, self._lower, self._upper, self._delta = adaptation.vectors(m)
        pose0 = model.reference_pose if initial_pose is None else initial_pose
        theta_x0 = dynamics.to_base_frame(nominal.theta_body, kinematics.rotation(np.asarray(pose0)[3:6]))
        self._theta0 = np.concatenate((nominal.dry, nominal.viscous, theta_x0))
        outside = (self._theta0 < self._lower) | (self._theta0 > self._upper)
        if np.any(outside):
            raise ValueError(f"adaptation bounds: initial estimates {self._theta0[outside].tolist()} "
                             f"(indices {np.flatnonzero(outside).tolist()}) lie outside [a, b]")
        super().__init__(model, gains=gains, period=period, initial_pose=initial_pose, name=name)

    def extra_state(self) -> dict:
        return {"parameter_estimates": self._theta0}

    def feedforward(self, sample, state):
        """eq. 14-30 (`_kernels.adaptive_law_into`: lambda, s_q, q_dot_r, e_x = -J^+ R e_q, x_dot_r,
        x_ddot_r, s_x, Y_q, Y_x, tau_ff = Y_q theta_q, f_ff = Y_x theta_x, phi = [Y_q^T s_q;
        Y_x^T s_x]), then the projected step of eq. 19, 31 (`projection.projected_step`)."""
        m = self.model.num_cables
        f64 = _kernels.as_f64
        theta = state["parameter_estimates"]
        to_x = sample.jacobian_pinv_r(self.model.winch_ratios)                      # -J^+ R
        f_ff, tau_ff, phi = np.empty(6), np.empty(m), np.empty(theta.shape[0])
        _kernels.adaptive_law_into(
            to_x, f64(self.model.winch_ratios), f64(sample.e_q), f64(sample.edot_q), f64(sample.qdot),
            f64(sample.qdot_d), f64(sample.twist_d), f64(sample.accel_d), f64(theta),
            float(self.adaptation.lambda0), float(self.nominal.mu), float(self.nominal.gravity),
            self.adaptation.s_x_form == "unit_consistent", f_ff, tau_ff, phi)
        theta[:] = projection.projected_step(
            theta, phi, self._gamma, self._lower, self._upper, self._delta, self.period)
        return f_ff, tau_ff

    def _fused_update(self):
        if type(self).feedforward is not DualSpaceAdaptive.feedforward:
            return None
        self._rows = self.layout.offsets(layouts.ADAPTIVE_FIELDS)
        self._bounds = np.ascontiguousarray(np.vstack((self._gamma, self._lower, self._upper,
                                                       self._delta)), dtype=np.float64)
        self._settings = np.array([self.adaptation.lambda0, self.nominal.mu, self.nominal.gravity,
                                   1.0 if self.adaptation.s_x_form == "unit_consistent" else 0.0,
                                   self.period], dtype=np.float64)
        return self._update_fused

    def _update_fused(self, measured, state):
        """`feedforward`, the projected step and the PD wrench in one compiled call
        (`_kernels.adaptive_update_into`); the generic path when it reports bad values (it
        raises the validated error)."""
        if _kernels.adaptive_update_into(self._cables, self._fk, self._inputs, self._rows, self._bounds,
                                         self._settings, measured, state) != 0:
            self._update(measured, state)
