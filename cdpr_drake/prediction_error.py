"""Prediction error of the filtered dynamics from the cable-tension sensors (composite adaptation).

Composite adaptation (Slotine and Li, "Composite adaptive control of robot manipulators",
Automatica 25(4), 1989) drives the estimates with the tracking error, as the paper's law does,
and with the error of the model's prediction of a measured quantity. A CDPR measures every
cable's tension, so the dynamics give two such predictions, each linear in the parameters:

    platform (eq. 6, 21):   W(x) t             = M x_ddot + C x_dot - f_g = Y_x(x_dot, x_ddot) theta_x
    winch (eq. 10, 15-16):  tau_m - R t - I_m q_ddot = F_v q_dot + F_s tanh(mu q_dot) = Y_q(q_dot) theta_q

Filtering. Both sides pass through the same low-pass H(s) = a / (s + a), so no acceleration
is ever used unfiltered. With theta_x in the base frame the acceleration columns of Y_x are
linear in x_ddot with constant coefficients, Y_x(x_dot, x_ddot) = Y_acc(x_ddot) + Y_x(x_dot, 0),
hence H[Y_acc(x_ddot)] = Y_acc(H[x_ddot]) and H[x_ddot] = a (x_dot - H[x_dot]) (s H(s) = a -
a H(s)): the filtered regressor needs the filtered velocity only.

Discretisation at the control period T: the step-invariant H(z) = (1 - beta) / (1 - beta
z^-1), beta = exp(-a T), applied to signals sampled once per period. The plant step of
`systems.plant` has a constant acceleration x_ddot = (x_dot_k - x_dot_{k-1}) / T, and for
that backward difference the identity holds exactly in discrete time:

    H[(v_k - v_{k-1}) / T] = (H[v]_k - H[v]_{k-1}) / T = c (v_k - H[v]_{k-1}),  c = (1 - beta) / T,

(c -> a as T -> 0), so eps below is exactly 0 with the true parameters and exact sensors, at
every sample, whatever the motion (the test checks it on random sequences).

The torque. The controller hands a wrench f to the tension distribution, which chooses
tensions t_TD with W t_TD = f in W's null space; the motors apply tau_m = tau_ff + R t_TD. The
controller does not see t_TD, but it knows P tau_m = f + P tau_ff for P = W R^-1 (W where the
distribution evaluated it) whatever the null-space choice. So the winch equation is used
projected by P, a wrench like the platform's (6 rows, newtons and newton metres):

    u = f + P (tau_ff - I_m q_ddot) - W t = P Y_q(q_dot) theta_q.

It holds when the distribution was feasible (W t_TD = f; a TD failure is counted by the
distribution block). The two directions of friction torque in P's null space are not seen by
this error; the tracking term of the law still adapts them.

Timing (`systems.controller`: the controller and the plant update at the same instants, each
from the other's values before the update): the tensions read at sample k are those of the
plant step from t_{k-1} to t_k, which started at the state x_{k-1} (the controller's held pose
estimate) and applied the outputs the controller computed at sample k - 2 (its held "before"
values: f, tau_ff and the pose the distribution used). So, at sample k,

    eps_x = H[W(x_{k-1}) t_k] - (Y_acc(c (x_dot_k - H[x_dot]_{k-1})) + H[Y_x(x_dot_{k-1}, 0)]) theta_x
    eps_q = H[f_{k-2} + P_{k-2} (tau_ff,k-2 - I_m (q_dot_k - q_dot_{k-1}) / T) - W(x_{k-2}) t_k]
            - H[P_{k-2} Y_q(q_dot_k)] theta_q,          P_{k-2} = W(x_{k-2}) R^-1,

and the adaptation direction is phi = Y^T s + kappa Y_f^T eps with Y_f = blockdiag(H[P Y_q],
Y_f,x) (`systems.composite`). The velocities are the encoders' (x_dot = -J^+ R q_dot); on the
rigid plant the winch friction of the step is linearised at q_dot_{k-1}, which Y_q(q_dot_k)
matches to O(T) except where the steep tanh(mu q_dot) crosses zero.

The capstan (beyond the 26 parameters: `systems.composite.CapstanEstimate`). A cable turns
through the angle beta_i at its drawing point A_i and slides over it at r_i q_dot_i; the
plant's capstan law (`cables`) is t_drum,i = t_i exp(mu beta_i sigma_i), sigma_i =
tanh(r_i q_dot_i / v0), beta_i = pi - acos(w_i . u_i) (w_i toward the winch, u_i toward B_i).
A sensor reads one side; the equation of the other side is then off by the loss:

- sensors at the drum (t_meas = t_drum): the winch equation above is exact; the platform gets
  t = t_meas e^(-mu x), x_i = beta_i sigma_i, so
      W t_meas = Y_x theta_x + g(mu),   g = W ((1 - e^(-mu x)) t_meas);
- sensors at the platform (t_meas = t): the platform equation is exact; the winch pulls
  against t_drum = t_meas e^(mu x), so
      u = P Y_q theta_q + g(mu),        g = W ((e^(mu x) - 1) t_meas);

both g = W loss, loss_i = s (e^(s mu x_i) - 1) t_meas,i = t_drum,i - t_i, s = -1 (drum) or +1
(platform), and dg / dmu = W (x_i e^(s mu x_i) t_meas,i). To first order g = mu W (beta sigma
t_meas): one more regressor column, linear in mu (t_drum ~ t (1 + mu beta sigma)). Its error,
at most sum_i |W_ki| t_i (mu x_i)^2 e^(mu |x_i|) / 2, is (mu beta)^2 / 2 ~ 1.2 % of a sliding
cable's tension at CoGiRo's fitted mu = 0.08 and beta ~ 1.9 rad (~10 N a cable, five times
the sensors' noise), 11 % at mu = 0.25; so the exponential is kept exactly and mu is adapted
along its linearisation at the estimate: the prediction subtracts H[g(mu_hat)] and the column
is H[dg / dmu (mu_hat)] (for a constant mu_hat the filter of the exact term, so eps = 0 with
the true mu; the direction Y_f^T eps of a linear model, locally). sigma is smoothed as the
plant's (v0 the scenario's sliding_speed): the sliding's sign through 0 is C^inf, like the
winch friction's tanh(mu q_dot); at rest sigma = 0, the column vanishes and the estimate holds.
W, beta and the timing are those of the equation the term enters (W(x_{k-1}) at the drum,
W(x_{k-2}) at the platform), sigma at q_dot_k.

One mu is shared by the drawing points: they are one kind of eyelet, and one column is excited
by any motion that slides cables, whereas 8 (one each) beside the 10 theta_x on the 6 rows of
the platform equation would be separable only by a rich motion. With the sensors at the
platform the term is in the winch equation, where it is nearly collinear with the dry friction
(r_i mu beta_i t_i sigma_i against F_s,i tanh(mu q_dot_i): both odd in the speed, apart by the
slowly varying factor beta_i t_i): mu and F_s are then told apart only as the tensions change.
With the sensors at the drum it is in the platform equation, which has no friction term.

The motors pay the loss (``compensate``): tau_ff += R loss, so that the platform gets the
tension the distribution chose, with loss_i from mu_hat and the latest readings at the pose
estimate x_k and the desired speeds q_dot_d (a feedforward: its sliding direction anticipates a
reversal and carries no encoder noise, as the winch friction's Y_q(q_dot_r)). mu has no
tracking term (its torque regressor, built from the readings, is what the prediction measures
directly).

The arithmetic is the compiled kernel `cdpr_drake._composite_kernels.prediction_step_into`;
the state's parts are `layouts.PREDICTION_FIELDS` (and `layouts.CAPSTAN_FIELDS`).
"""

from __future__ import annotations

import math


def filter_coefficients(bandwidth: float, period: float) -> tuple[float, float]:
    """(beta, c) of the discretised H(s) = a / (s + a) at period T: beta = exp(-a T) and
    c = (1 - beta) / T, the gain of H[x_ddot] = c (x_dot - H[x_dot]) (module docstring)."""
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth: {bandwidth!r} given; a positive filter bandwidth a [rad/s] required")
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period: {period!r} given; a positive period [s] required")
    beta = math.exp(-bandwidth * period)
    return beta, (1.0 - beta) / period


def check_composite(kappa: float, bandwidth: float) -> None:
    """The prediction term's weight kappa (finite, >= 0: 0 is the adaptive law) and the
    bandwidth a of H(s) = a / (s + a) (> 0); else a ValueError naming the field."""
    if not (math.isfinite(kappa) and kappa >= 0):
        raise ValueError(f"kappa: {kappa!r} given; a finite weight >= 0 required (0: the adaptive law)")
    if not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth: {bandwidth!r} given; a positive filter bandwidth a [rad/s] required")


def check_capstan_estimate(gamma: float, bounds, delta: float, initial: float, sliding_speed: float) -> None:
    """The settings of the drawing-point friction estimate mu ("The capstan"): a gain >= 0,
    projection bounds [a, b] with 0 <= a <= b (a capstan only dissipates), the initial estimate
    in them, a positive boundary layer and sliding speed v0, all finite; else a ValueError
    naming the field."""
    for name, value in (("gamma", gamma), ("delta", delta), ("initial", initial), ("sliding_speed", sliding_speed)):
        if not math.isfinite(value):
            raise ValueError(f"{name}: {value!r} given; a finite number required")
    if not gamma >= 0:
        raise ValueError(f"gamma: {gamma!r} given; a gain >= 0 required")
    if not (delta > 0 and sliding_speed > 0):
        raise ValueError(f"delta/sliding_speed: {(delta, sliding_speed)!r} given; positive values required")
    bounds = list(bounds)
    if len(bounds) != 2 or not all(math.isfinite(v) for v in bounds) or not 0 <= bounds[0] <= bounds[1]:
        raise ValueError(f"bounds: {bounds!r} given; [a, b] with 0 <= a <= b required (a friction "
                         "coefficient: a capstan only dissipates)")
    if not bounds[0] <= initial <= bounds[1]:
        raise ValueError(f"initial: {initial!r} given; a value in bounds {bounds} required")
