"""The CDPR model: geometry, winches, tension limits and platform inertia.

`CdprModel` describes any m-cable, 6-DOF robot; `cogiro()` builds the 8-cable CoGiRo robot
from the measured data shipped in ``data/cogiro.yaml`` (sources are given in that file).
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import numpy as np

from . import _kernels

GRAVITY = 9.81  # m/s^2, the value of the seed paper's data and of the static checks

#: The control period [s] of the paper's controllers: CoGiRo's 2 kHz loop (Section V).
CONTROL_PERIOD = 5e-4

#: CoGiRo's home pose "0" of the pick-and-place (Fig. 5): centre of the workspace, 1 m up.
COGIRO_HOME_POSE = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


class ModelError(ValueError):
    """A model field holds a value outside what is allowed; the message names field and value."""


def checked_array(name: str, value, shape: tuple | None) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (any shape if None), or a ModelError (a
    ValueError) naming ``name``, the value and what is required."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:  # also ragged nested lists
        raise ModelError(f"{name}: {value!r} is not numeric ({e})") from None
    if shape is not None and a.shape != shape:
        raise ModelError(f"{name}: shape {a.shape} given; {shape} required")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{name}: {value!r} has non-finite entries; finite numbers required")
    return a


#: The metadata key of a scenario field that holds one value per cable (`per_cable_field`).
PER_CABLE = "per_cable"


def per_cable_field(*default: float):
    """A dataclass field of per-cable values, ``default`` by default: one value (for every
    cable) or one per cable, read by `per_cable`; a scenario may write the one value as a plain
    number (`config.loading` reads ``3.0e5`` as ``[3.0e5]``)."""
    return dataclasses.field(default_factory=lambda: list(default), metadata={PER_CABLE: True})


def per_cable(name: str, value, m: int, *, positive: bool = False) -> np.ndarray:
    """``value`` (one value, broadcast, or m values) as m finite values >= 0 (> 0 if
    ``positive``), one per cable, winch or motor, or a ValueError naming ``name``, the value and
    what is allowed: the one broadcast of a per-cable coefficient (gains, friction, nominal
    friction, the elastic cables' constants)."""
    a = np.array(value, dtype=float).ravel()
    if a.size == 1:
        a = np.full(m, a[0])
    if a.shape != (m,) or not np.all(np.isfinite(a)) or np.any(a <= 0 if positive else a < 0):
        raise ValueError(f"{name} = {np.asarray(value).tolist()!r}; one value or {m} values "
                         f"(finite, {'>' if positive else '>='} 0) required")
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class CdprModel:
    """An m-cable, 6-DOF cable-driven parallel robot (the quantities of eq. 1-10).

    Construct with keyword arguments; every array is validated and copied. Per-cable
    quantities given as a scalar are broadcast to all m cables.

    Attributes:
        exit_points: (m, 3) cable exit points a_i in the base frame [m] (eq. 2).
        attachment_points: (m, 3) attachment points b_i in the platform frame [m] (eq. 2).
        winch_ratios: (m,) r_i, metres of cable per motor radian (eq. 1).
        motor_inertia: (m,) I_m, motor-side inertia of each winch [kg m^2] (eq. 10).
        tension_min, tension_max: (m,) admissible tension bounds [N] (eq. 9).
        platform_mass: m_p [kg].
        platform_com: (3,) COM of the platform in the platform frame, from P [m].
        platform_inertia: (3, 3) inertia tensor at the COM, platform axes [kg m^2]
            (a tensor: off-diagonal entries are minus the products of inertia).
        reference_pose: pose at which q = 0; sets l0 of the winding law l = l0 - r q.
        gravity: g [m/s^2], along -z of the base frame.
        name: a label for reports.
        motor_torque_limit: (m,) the largest |tau_m| of eq. 10 a motor gives [N m] (inf: none).
        motor_speed_limit: (m,) the largest |q_dot| of a motor [rad/s] (inf: none).
    """

    exit_points: np.ndarray
    attachment_points: np.ndarray
    winch_ratios: np.ndarray
    motor_inertia: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    platform_mass: float
    platform_com: np.ndarray
    platform_inertia: np.ndarray
    reference_pose: np.ndarray = dataclasses.field(
        default_factory=lambda: np.array(COGIRO_HOME_POSE))
    gravity: float = GRAVITY
    name: str = "cdpr"
    motor_torque_limit: np.ndarray = np.inf
    motor_speed_limit: np.ndarray = np.inf
    #: l0 of l = l0 - r q (eq. 1 with the winding sign of the README's "Modelling choices"): the
    #: cable lengths at `reference_pose`.
    reference_lengths: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self):
        a = checked_array("exit_points", self.exit_points, None)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ModelError(f"exit_points: shape {a.shape} given, (m, 3) required")
        m = a.shape[0]
        if m < 6:
            raise ModelError(f"exit_points: {m} cables given, at least 6 required for 6 DOF")
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("exit_points", a)
        set_("attachment_points", checked_array("attachment_points", self.attachment_points, (m, 3)))
        for key in ("winch_ratios", "motor_inertia", "tension_min", "tension_max"):
            v = np.broadcast_to(checked_array(key, getattr(self, key), ()), (m,)).copy() \
                if np.ndim(getattr(self, key)) == 0 else getattr(self, key)
            set_(key, checked_array(key, v, (m,)))
        if np.any(self.winch_ratios <= 0):
            raise ModelError(f"winch_ratios: {self.winch_ratios.tolist()} given; each r_i > 0 required")
        for key in ("motor_torque_limit", "motor_speed_limit"):
            try:
                limit = np.array(np.broadcast_to(np.asarray(getattr(self, key), dtype=float), (m,)))
            except (TypeError, ValueError):
                limit = np.full(m, np.nan)           # refused just below, naming the field
            if not np.all(limit > 0):                # NaN fails too; inf: no limit
                raise ModelError(f"{key}: {getattr(self, key)!r} given; one or {m} values > 0 "
                                 "(inf: no limit) required")
            set_(key, limit)
        if np.any(self.motor_inertia < 0):
            raise ModelError(f"motor_inertia: {self.motor_inertia.tolist()} given; >= 0 required")
        if np.any(self.tension_min < 0) or np.any(self.tension_min > self.tension_max):
            raise ModelError(
                f"tension_min/tension_max: [{self.tension_min.tolist()}, {self.tension_max.tolist()}]"
                " given; 0 <= t_min <= t_max required")
        try:
            mass = float(self.platform_mass)
        except (TypeError, ValueError):
            mass = float("nan")  # reported just below, with the field's name
        if not np.isfinite(mass) or mass <= 0:
            raise ModelError(f"platform_mass: {self.platform_mass!r} given; a positive mass required")
        set_("platform_mass", mass)
        set_("platform_com", checked_array("platform_com", self.platform_com, (3,)))
        inertia = checked_array("platform_inertia", self.platform_inertia, (3, 3))
        if not np.allclose(inertia, inertia.T) or np.linalg.eigvalsh(inertia).min() < 0:
            raise ModelError(f"platform_inertia: {inertia.tolist()} given; a symmetric positive "
                             "semi-definite tensor required")
        set_("platform_inertia", inertia)
        set_("reference_pose", checked_array("reference_pose", self.reference_pose, (6,)))
        set_("gravity", float(checked_array("gravity", self.gravity, ())))
        # inverse kinematics at the reference pose (eq. 2-3, the kernels `kinematics` wraps)
        pose = _kernels.as_f64(self.reference_pose)
        Q = np.empty((3, 3))
        _kernels.rotation_into(pose[3:6], Q)
        _, lengths, _, jacobian = _kernels.cable_geometry(
            _kernels.as_f64(self.attachment_points), _kernels.as_f64(self.exit_points), pose[0:3], Q)
        rank = np.linalg.matrix_rank(jacobian, tol=1e-9)
        if rank < 6:
            raise ModelError(f"exit_points/attachment_points: the Jacobian at reference_pose has rank "
                             f"{rank}; 6 independent cables required")
        set_("reference_lengths", lengths)

    @property
    def num_cables(self) -> int:
        return self.exit_points.shape[0]

    @classmethod
    def from_yaml(cls, path: str | Path, **overrides) -> "CdprModel":
        """Builds a model from a YAML file in the layout of the shipped ``cogiro.yaml``."""
        from pydrake.common.yaml import yaml_load  # a YAML reader only; no systems framework
        data = yaml_load(filename=str(path))
        return cls.from_dict(data, **{"name": Path(path).stem, **overrides})

    @classmethod
    def from_dict(cls, data: dict, *, name: str = "cdpr", **overrides) -> "CdprModel":
        """Builds a model from the nested dict layout of ``cogiro.yaml``.

        The printed inertia uses products of inertia (Ixy = integral of x y dm), so the tensor
        takes the negated off-diagonal entries (see the file's note).
        """
        try:
            winch = data["winch"]
            platform = data["platform"]
            printed = np.array(platform["inertia_at_com"], dtype=float)
            ratio = float(winch["drum_radius"]) / float(winch["gear_ratio"])
            t_min, t_max = data["tension_limits"]
            kwargs = dict(
                exit_points=data["exit_points"],
                attachment_points=data["attachment_points"],
                winch_ratios=ratio,
                motor_inertia=float(winch["inertia_at_motor"]),
                tension_min=float(t_min),
                tension_max=float(t_max),
                platform_mass=platform["mass"],
                platform_com=platform["com"],
                platform_inertia=products_to_tensor(printed),
                name=name,
                motor_torque_limit=float(winch.get("torque_limit", np.inf)),
                motor_speed_limit=float(winch.get("speed_limit", np.inf)),
            )
        except KeyError as e:
            raise ModelError(f"model data: missing field {e}; see cdpr_drake/data/cogiro.yaml") from None
        kwargs.update(overrides)
        return cls(**kwargs)


def products_to_tensor(printed: np.ndarray) -> np.ndarray:
    """Inertia tensor from a matrix printed with products of inertia off the diagonal."""
    printed = np.asarray(printed, dtype=float)
    return 2.0 * np.diag(np.diag(printed)) - printed


def cogiro_data_path() -> Path:
    """Path of the shipped CoGiRo data file (with its sources)."""
    return Path(str(resources.files("cdpr_drake") / "data" / "cogiro.yaml"))


def cogiro(**overrides) -> CdprModel:
    """The CoGiRo robot (8 cables, 6 DOF, suspended) from its measured data sheet.

    Keyword arguments override model fields, e.g. ``cogiro(motor_inertia=0.0)``.
    """
    return CdprModel.from_yaml(cogiro_data_path(), **{"name": "cogiro", **overrides})
