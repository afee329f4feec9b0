"""Vibration modes of the elastic CDPR held by its joint PD: why a realistic run rings.

The platform on each cable's spring k_i = EA_i / L_i in series with the motor held by the PD's
joint stiffness K_p (eq. 12), linearised about a static pose: M_bar z_ddot + D_bar z_dot + K_bar z
= S u in z = [dx; dq] (eq. V1, with M(theta) of eq. 7 and J of eq. 3), its state space (eq.
V2-V3) and the loop sampled as the diagram closes it (eq. V4-V5). Derived, with what it neglects
and why the matrices come from the model, in docs/theory/vibration.md; `tests/test_vibration.py`
checks the modes against the elastic plant's own step.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .truth import cables
from . import dynamics, kinematics, tension
from .layouts import Layout
from .model import CdprModel, per_cable


@dataclasses.dataclass(frozen=True)
class Modes:
    """The oscillatory modes, slowest first: ``frequencies`` [Hz] (damped, |Im lambda| / 2 pi),
    ``damping_ratios`` (-Re lambda / |lambda|) and ``shapes`` (2(6 + m), one column a mode: the
    complex eigenvector [z; z_dot] of the first-order system)."""

    frequencies: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray


def output_layout(num_cables: int) -> Layout:
    """The rows of y (eq. V3): ``tensions``, ``motor_angles``, ``motor_speeds`` (m each), ``pose`` (6)."""
    m = int(num_cables)
    return Layout((("tensions", m), ("motor_angles", m), ("motor_speeds", m), ("pose", 6)))


@dataclasses.dataclass(frozen=True)
class Linearisation:
    """The elastic robot held by its joint PD, linearised about a static pose (eq. V1):
    ``mass`` M_bar, ``damper`` D_bar, ``stiffness`` K_bar (n x n, n = 6 + m, the PD's K_p and
    K_d included), the stretch map ``cables`` B = [J, R] (m x n) and each cable's stiffness
    ``k`` = EA / L and damping ``c`` = beta k (m each)."""

    mass: np.ndarray
    damper: np.ndarray
    stiffness: np.ndarray
    cables: np.ndarray
    k: np.ndarray
    c: np.ndarray

    def state_space(self) -> tuple:
        """(A, B, C, D) of eq. V2-V3: the state [z; z_dot] (2n), the input u (m), the outputs y
        (rows: `output_layout`), D = 0."""
        n, m = self.mass.shape[0], self.cables.shape[0]
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.linalg.solve(self.mass, self.stiffness)
        a[n:, n:] = -np.linalg.solve(self.mass, self.damper)
        torque = np.zeros((n, m))
        torque[6:, :] = np.eye(m)
        b = np.zeros((2 * n, m))
        b[n:] = np.linalg.solve(self.mass, torque)
        layout = output_layout(m)
        rows = layout.rows
        c = np.zeros((layout.size, 2 * n))
        c[rows["tensions"], :n] = self.k[:, None] * self.cables
        c[rows["tensions"], n:] = self.c[:, None] * self.cables
        c[rows["motor_angles"], 6:n] = np.eye(m)
        c[rows["motor_speeds"], n + 6:] = np.eye(m)
        c[rows["pose"], 0:6] = np.eye(6)
        return a, b, c, np.zeros((layout.size, m))


def linearise(model: CdprModel, pose, theta, tensions, *, axial_stiffness, damping,
              drum_side_length, kp, kd) -> Linearisation:
    """M_bar, D_bar, K_bar and B of eq. V1 (docs/theory/vibration.md) at ``pose`` with the base-frame
    inertial parameters ``theta`` (eq. 22-23, platform and payload) and the rest ``tensions``
    t; ``axial_stiffness`` EA [N], ``damping`` beta [s] (c = beta k), ``drum_side_length`` d
    [m], joint PD gains ``kp`` [N m/rad], ``kd`` [N m s/rad] (one value or one per cable each)."""
    m = model.num_cables
    ea = per_cable("axial_stiffness", axial_stiffness, m, positive=True)
    beta = per_cable("damping", damping, m)
    geo = kinematics.cable_geometry(model, pose)
    L = cables.equilibrium_lengths(kinematics.cable_lengths(model, pose), tensions, ea,
                                   per_cable("drum_side_length", drum_side_length, m))
    k = ea / L
    B = np.hstack((geo.jacobian, np.diag(model.winch_ratios)))
    n = 6 + m
    mass = np.zeros((n, n))
    mass[:6, :6] = dynamics.mass_matrix(theta)
    mass[6:, 6:] = np.diag(model.motor_inertia)
    stiffness = B.T @ (k[:, None] * B)
    stiffness[6:, 6:] += np.diag(per_cable("kp", kp, m))
    damper = B.T @ ((beta * k)[:, None] * B)
    damper[6:, 6:] += np.diag(per_cable("kd", kd, m))
    return Linearisation(mass, damper, stiffness, B, k, beta * k)


def at_rest(model: CdprModel, pose, body_parameters, elastic: cables.ElasticCables, *, kp, kd) -> Linearisation:
    """`linearise` with the platform at rest at ``pose`` carrying ``body_parameters`` (platform
    frame, eq. 23: platform and payload), each cable at the tension distribution's rest
    tension (W t = -f_g), the cables ``elastic``, the PD gains ``kp``, ``kd``."""
    pose = np.asarray(pose, dtype=float)
    theta = dynamics.to_base_frame(np.asarray(body_parameters, dtype=float), kinematics.rotation(pose[3:6]))
    rest = tension.distribute(kinematics.wrench_matrix(model, pose), -dynamics.gravity_wrench(theta, model.gravity),
                              model.tension_min, model.tension_max,
                              "polygon" if model.num_cables == 8 else "qp").tensions
    return linearise(model, pose, theta, rest, axial_stiffness=elastic.axial_stiffness, damping=elastic.damping,
                     drum_side_length=elastic.drum_side_length, kp=kp, kd=kd)


def modes(a) -> Modes:
    """The oscillatory modes of x_dot = A x (eigenvalues with Im lambda > 0), slowest first."""
    values, vectors = np.linalg.eig(a)
    # rigid-body directions (motors free) are eigenvalues 0 to rounding: not modes
    oscillating = np.flatnonzero(values.imag > 1e-6 * np.abs(values).max())
    order = oscillating[np.argsort(values[oscillating].imag)]
    lam = values[order]
    return Modes(lam.imag / (2.0 * np.pi), -lam.real / np.abs(lam), vectors[:, order])


def sampled_modes(a_d, period: float) -> Modes:
    """The oscillatory modes of X_{k+1} = A_d X_k sampled every ``period`` s: lambda = ln(z) / h
    for each eigenvalue z off the real axis (Im z > 0, below the Nyquist frequency)."""
    values, vectors = np.linalg.eig(a_d)
    keep = np.flatnonzero((values.imag > 1e-12) & (np.abs(values) > 0))
    lam = np.log(values[keep]) / period
    order = np.argsort(lam.imag)
    lam = lam[order]
    return Modes(lam.imag / (2.0 * np.pi), -lam.real / np.abs(lam), vectors[:, keep[order]])


def closed_loop_modes(model: CdprModel, pose, theta, tensions, *, axial_stiffness, damping,
                      drum_side_length, kp, kd) -> Modes:
    """The modes of M_bar z_ddot + D_bar z_dot + K_bar z = 0 (docs/theory/vibration.md, eq. V1; the arguments
    of `linearise`)."""
    return modes(linearise(model, pose, theta, tensions, axial_stiffness=axial_stiffness, damping=damping,
                           drum_side_length=drum_side_length, kp=kp, kd=kd).state_space()[0])


def _pd_rows(ad, rows, read, tensions, gains, period: float, distribution, reference) -> np.ndarray:
    """Writes the held PD torque's rows of `sampled_loop`'s ``ad``: -K_p (dq - delta q) - K_d
    dq_dot on the encoders' ``read``, with ``reference`` plus K_p D / r + K_d D_dot / r (eq. D8),
    with ``distribution`` through R T_f W R^-1 (eq. 12); ``gains`` = (K_p, K_d, r). Returns the
    tension rows the damping's filter reads (t, or t - t_m of the sample before: eq. D9)."""
    kp, kd, r = gains
    pd = -np.hstack((np.diag(kp), np.diag(kd))) @ read
    pd[:, rows["h"]] += np.diag(kp)
    if reference is not None:
        stretch_rate, stretch = _stretch_reference_rows(ad, rows, tensions, distribution, reference, r, period)
        pd += (kp / r)[:, None] * stretch + (kd / r)[:, None] * stretch_rate
        if reference.unexplained:
            tensions = tensions.copy()
            tensions[:, rows["tm"]] -= np.eye(r.shape[0])
    if distribution is not None:
        pd = (r[:, None] * distribution.jacobian @ distribution.wrench_matrix / r[None, :]) @ pd
    ad[rows["p"], :] = pd
    return tensions


def _stretch_reference_rows(ad, rows, tensions, distribution: Distribution, reference: StretchReference, r,
                            period: float) -> tuple:
    """Eq. D8: writes into ``ad`` the rows of the stretch reference's states (``rows``:
    `sampled_parts`) and returns the rows (over X_k) of the reference stretch's rate D_dot and of
    D itself (m each): t_TD = R^-1 p (the distribution of the held wrench), v = H_i[P_N t_TD],
    t_m = P_N v, t_d = H_T[t] + t_m - H_T[t_m], D = sigma t_d, D_dot = a' (D - H[D]) with the
    step-invariant filters of `_kernels.low_pass` (eq. S7-S8)."""
    m = r.shape[0]
    size = ad.shape[0]
    eye = np.eye(m)
    internal = distribution.internal()
    t_td = np.zeros((m, size))
    t_td[:, rows["p"]] = np.diag(1.0 / r)
    if reference.internal_bandwidth is None:
        t_m = internal @ t_td
    else:
        bi = np.exp(-reference.internal_bandwidth * period)
        v = (1.0 - bi) * (internal @ t_td)
        v[:, rows["v"]] += bi * eye
        ad[rows["v"], :] = v
        t_m = internal @ v
    slow = np.exp(-period / reference.tension_time_constant)
    ht = (1.0 - slow) * tensions
    ht[:, rows["ht"]] += slow * eye
    hm = (1.0 - slow) * t_m
    hm[:, rows["hm"]] += slow * eye
    ad[rows["ht"], :] = ht
    ad[rows["hm"], :] = hm
    t_d = ht + t_m - hm
    ad[rows["tm"], :] = t_m
    D = reference.slope[:, None] * t_d
    beta = np.exp(-reference.rate_bandwidth * period)
    g = (1.0 - beta) * D
    g[:, rows["g"]] += beta * eye
    ad[rows["g"], :] = g
    rate = D.copy()
    rate[:, rows["g"]] -= eye
    return (1.0 - beta) / period * rate, D


def expm(a) -> np.ndarray:
    """e^A by scaling and squaring: A / 2^s with a norm <= 1/2, its Taylor series to 1e-17, then
    squared s times."""
    a = np.asarray(a, dtype=float)
    norm = np.abs(a).sum(axis=1).max() if a.size else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = a / 2.0 ** squarings
    out = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for j in range(1, 20):     # 0.5^20 / 20! < 1e-24
        term = term @ scaled / j
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


def zero_order_hold(a, b, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of eq. V4: x_dot = A x + B u with u held over each ``period``, from the
    exponential of [[A, B], [0, 0]] h (Van Loan)."""
    a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.asarray(b, dtype=float).reshape(len(a), -1)
    nx, nu = b.shape
    big = np.zeros((nx + nu, nx + nu))
    big[:nx, :nx] = a
    big[:nx, nx:] = b
    e = expm(big * period)
    return e[:nx, :nx], e[:nx, nx:]


@dataclasses.dataclass(frozen=True)
class Distribution:
    """The tension distribution (eq. 9) linearised about a rest: ``jacobian`` T_f = dt_TD / df
    (m x 6, W T_f = I) and the wrench matrix ``wrench_matrix`` W (6 x m) it was taken at."""

    jacobian: np.ndarray
    wrench_matrix: np.ndarray

    def internal(self) -> np.ndarray:
        """P_N = I - W^+ W (m x m): the internal tensions' projector (null space of W)."""
        W = self.wrench_matrix
        return np.eye(W.shape[1]) - np.linalg.pinv(W) @ W


@dataclasses.dataclass(frozen=True)
class StretchReference:
    """The stretch-aware reference of eq. S6-S8 (`stretch`) linearised about a rest (eq. D8 of
    docs/studies/damping.md): ``slope`` sigma = ds_d / dt_d of eq. S2 per cable (m), the dirty
    derivative's ``rate_bandwidth`` a [rad/s] (S7), the slow filter's ``tension_time_constant``
    T_t [s] (S8), the internal tensions' low-pass ``internal_bandwidth`` w_i [rad/s] (None: none)
    and whether the damping yields to the unexplained tension t - t_d (``unexplained``, eq. D9)."""

    slope: np.ndarray
    rate_bandwidth: float
    tension_time_constant: float
    internal_bandwidth: float | None = None
    unexplained: bool = False


def distribution_at_rest(model: CdprModel, pose, body_parameters, step: float = 1e-2) -> Distribution:
    """`Distribution` of the model's method (polygon for m = 8, else qp) at the rest wrench of
    ``body_parameters`` (platform frame) at ``pose``: T_f by central differences of ``step`` N
    (N m) on each wrench component (the distribution has no closed-form derivative)."""
    pose = np.asarray(pose, dtype=float)
    theta = dynamics.to_base_frame(np.asarray(body_parameters, dtype=float), kinematics.rotation(pose[3:6]))
    W = kinematics.wrench_matrix(model, pose)
    f0 = -dynamics.gravity_wrench(theta, model.gravity)
    method = "polygon" if model.num_cables == 8 else "qp"
    T = np.empty((model.num_cables, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = step
        T[:, j] = (tension.distribute(W, f0 + e, model.tension_min, model.tension_max, method).tensions
                   - tension.distribute(W, f0 - e, model.tension_min, model.tension_max, method).tensions) / (2 * step)
    return Distribution(T, W)


def stretch_slope(model: CdprModel, pose, tensions, *, axial_stiffness, drum_side_length) -> np.ndarray:
    """sigma = ds / dt of eq. S2, s = (l + d) t / (EA + t): (l + d) EA / (EA + t)^2 per cable at the
    chords l of ``pose`` and ``tensions`` (the believed EA and d, one value or one per cable)."""
    m = model.num_cables
    ea = per_cable("axial_stiffness", axial_stiffness, m, positive=True)
    d = per_cable("drum_side_length", drum_side_length, m)
    t = np.asarray(tensions, dtype=float)
    return (kinematics.cable_lengths(model, pose) + d) * ea / (ea + t) ** 2


def stretch_loop_at_rest(model: CdprModel, pose, body_parameters, belief, unexplained: bool = False) -> dict:
    """The ``distribution`` and ``reference`` arguments of `sampled_loop` for a controller that
    believes ``belief`` (a `stretch.CableStretchBelief`: EA, d, a, T_t, w_i), at rest at
    ``pose`` carrying ``body_parameters`` (platform frame) under the distribution's tensions;
    ``unexplained``: its damping yields to t - t_d (eq. D9)."""
    distribution = distribution_at_rest(model, pose, body_parameters)
    theta = dynamics.to_base_frame(np.asarray(body_parameters, dtype=float), kinematics.rotation(np.asarray(pose)[3:6]))
    rest = tension.distribute(distribution.wrench_matrix, -dynamics.gravity_wrench(theta, model.gravity),
                              model.tension_min, model.tension_max,
                              "polygon" if model.num_cables == 8 else "qp").tensions
    slope = stretch_slope(model, pose, rest, axial_stiffness=belief.axial_stiffness,
                          drum_side_length=belief.drum_side_length)
    return {"distribution": distribution, "reference": StretchReference(
        slope, belief.rate_bandwidth, belief.tension_time_constant, belief.internal_tension_bandwidth, unexplained)}


def reference_recursion(distribution: Distribution, reference: StretchReference, *, period: float, kp, kd,
                        winch_ratios) -> np.ndarray:
    """The controller's own loop of eq. D8 with the plant left out (it does not move at the
    control rate): the held wrench f, the filter H[D] and (with w_i) the low-passed internal
    tensions v, X = [f; H[D]; v], from f_{k+1} = W R^-1 (K_p D_k + K_d D_dot_k) / r with D =
    sigma P_N v (v = H_i[P_N T_f f]; P_N T_f f without w_i) and D_dot = a' (D - H[D]) (eq. S7).
    Its spectral radius is that of `sampled_loop`'s eigenvalue at the Nyquist frequency to a few
    per cent (tests/test_stretch_damping.py); above 1 the references diverge at the control rate."""
    W, T = distribution.wrench_matrix, distribution.jacobian
    m = T.shape[0]
    r = np.asarray(winch_ratios, dtype=float)
    kp, kd = per_cable("kp", kp, m), per_cable("kd", kd, m)
    beta = np.exp(-reference.rate_bandwidth * period)
    rate = (1.0 - beta) / period
    internal = distribution.internal() @ T                 # P_N T_f: internal tensions per wrench
    nv = 0 if reference.internal_bandwidth is None else m
    size = 6 + m + nv
    f, g, v = slice(0, 6), slice(6, 6 + m), slice(6 + m, size)
    D = np.zeros((m, size))                                # D_k over X_{k-1} (t_TD of the held f)
    if nv:
        bi = np.exp(-reference.internal_bandwidth * period)
        v_new = np.zeros((m, size))
        v_new[:, f] = (1.0 - bi) * internal
        v_new[:, v] = bi * np.eye(m)
        D = reference.slope[:, None] * (distribution.internal() @ v_new)
    else:
        D[:, f] = reference.slope[:, None] * internal
    D_dot = rate * D
    D_dot[:, g] -= rate * np.eye(m)
    out = np.zeros((size, size))
    out[f] = W @ (((kp * D.T).T + (kd * D_dot.T).T) / (r * r)[:, None])
    out[g] = (1.0 - beta) * D
    out[g, g] += beta * np.eye(m)
    if nv:
        out[v] = v_new
    return out


def sampled_parts(num_cables: int, encoder_delay: int, filter_order: int, reference: bool = False) -> Layout:
    """The parts of the sampled loop's state X (eq. V5): ``x`` [z; z_dot] (2(6 + m)), ``e`` the
    encoder register (2m a sample of delay, oldest first), ``p`` the controller's held torque
    (m), ``f`` the damping filters (m x n_f, one cable after the other), ``h`` the damping
    block's held reference shift delta q (m), ``w`` its held torque (m); with the stretch
    ``reference`` (eq. D8, m each, else empty): ``v`` the low-passed internal tensions, ``ht``
    and ``hm`` the slow filters H_T of the tensions and of the model tensions, ``g`` the filter
    H of the reference stretch, ``tm`` the model tensions of the sample before."""
    m = int(num_cables)
    n = m if reference else 0
    return Layout((("x", 2 * (6 + m)), ("e", 2 * m * int(encoder_delay)), ("p", m),
                   ("f", m * int(filter_order)), ("h", m), ("w", m),
                   ("v", n), ("ht", n), ("hm", n), ("g", n), ("tm", n)))


def sampled_loop(open_loop: Linearisation, *, period: float, kp, kd, winch_ratios, encoder_delay: int,
                 feedback=None, distribution: Distribution | None = None,
                 reference: StretchReference | None = None) -> tuple:
    """(A_d, B_d, C_d, D_d) of eq. V5: ``open_loop`` (`linearise` with kp = kd = 0) sampled at
    ``period`` (eq. V4), its joint PD ``kp``, ``kd`` closed through ``encoder_delay`` samples
    of encoder delay and the controller's one-period hold, and the damping law ``feedback``
    (an `active_damping.TensionFeedback`, eq. D3: its reference shift read by the PD, its torque
    added, both through the block's hold; None: none). With ``distribution`` the PD's torque
    goes through the wrench and the tension distribution, R T_f W R^-1 (K_p e_q + K_d e_q_dot)
    (eq. 12; None: each motor's own PD torque); with ``reference`` (needs ``distribution``) the
    PD reads the stretch-aware references of eq. S6-S8 (eq. D8 of docs/studies/damping.md). The
    input is a torque added to the motors' (m), the outputs y of eq. V3 (`output_layout`) read
    from x_k; the state X: `sampled_parts` (docs/theory/vibration.md)."""
    m = open_loop.cables.shape[0]
    a, b, c, _ = open_loop.state_space()
    phi, gamma = zero_order_hold(a, b, period)
    nx = a.shape[0]
    delay = int(encoder_delay)
    kp, kd = per_cable("kp", kp, m), per_cable("kd", kd, m)
    r = np.asarray(winch_ratios, dtype=float)
    if feedback is None:
        af, bf, cf, df, speed_gain = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)), 0.0
    else:
        (af, bf, cf, df), speed_gain = feedback.discrete(period), feedback.speed_gain
    if reference is not None and distribution is None:
        raise ValueError("reference: the stretch-aware reference reads the distribution's tensions; "
                         "a distribution required")
    parts = sampled_parts(m, delay, af.shape[0], reference is not None)
    rows = parts.rows
    ad = np.zeros((parts.size, parts.size))
    ad[rows["x"], rows["x"]] = phi
    ad[rows["x"], rows["p"]] = gamma
    ad[rows["x"], rows["w"]] = gamma
    rows_y = output_layout(m).rows
    measured = np.vstack((c[rows_y["motor_angles"]], c[rows_y["motor_speeds"]]))   # [dq; dq_dot] of x
    read = np.zeros((2 * m, parts.size))           # what the controller reads at sample k
    if delay:
        e0 = rows["e"].start
        read[:, e0:e0 + 2 * m] = np.eye(2 * m)     # the oldest reading
        for j in range(delay - 1):                 # the register shifts towards its head
            ad[e0 + 2 * m * j:e0 + 2 * m * (j + 1), e0 + 2 * m * (j + 1):e0 + 2 * m * (j + 2)] = np.eye(2 * m)
        ad[rows["e"].stop - 2 * m:rows["e"].stop, rows["x"]] = measured
    else:
        read[:, rows["x"]] = measured
    tensions = np.zeros((m, parts.size))
    tensions[:, rows["x"]] = c[rows_y["tensions"]]
    tensions = _pd_rows(ad, rows, read, tensions, (kp, kd, r), period, distribution, reference)
    eye = np.eye(m)
    ad[rows["f"], :] += np.kron(eye, bf) @ tensions
    ad[rows["f"], rows["f"]] += np.kron(eye, af)
    scale = (r / kp)[:, None] if feedback is not None else np.zeros((m, 1))
    ad[rows["h"], :] += scale * (np.kron(eye, df) @ tensions)
    ad[rows["h"], rows["f"]] += scale * np.kron(eye, cf)
    ad[rows["w"], :] -= speed_gain * read[m:]
    bd = np.zeros((parts.size, m))
    bd[rows["x"]] = gamma
    cd = np.zeros((c.shape[0], parts.size))
    cd[:, rows["x"]] = c
    return ad, bd, cd, np.zeros((c.shape[0], m))
