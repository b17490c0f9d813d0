"""Desired base trajectories r_des(t) = (x, y, theta) for platform-only studies.

Each trajectory is a smooth function of time ``t -> (r, rd, rdd)`` (world frame; m,
rad and their rates) that starts at rest at the origin, where the platform starts:
position and velocity are continuous everywhere, so the feedback-linearizing
controller of the type (1,2) platform (docs/architecture.md, section 6) gets a bounded
acceleration feedforward ``rdd`` and no step in the tracking error.

:class:`BaseTrajectoryConfig` is the ``base_trajectory:`` section of a scenario: it
names the kind, holds the parameters of every kind, validates them (parameters that
would step the position or the velocity are refused) and makes the trajectory.
:class:`BaseTrajectorySource` outputs a trajectory as r_des, rd_des, rdd_des ports.
"""

import dataclasses
import functools
import math
import typing

import numpy as np

from pydrake.systems.framework import LeafSystem, OutputPort

from wbimp_drake.control.admittance import validate_admittance
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector, require_positive

# The kinds of base_trajectory.kind, and the fields each one reads.
KIND_FIELDS = {
    "none": (),
    "point_to_point": ("goal", "duration", "start"),
    "circle": ("radius", "speed", "ramp", "yaw_ratio"),
    "figure_eight": ("a", "b", "c", "period"),
    "rotation_about_point": ("point", "angle", "duration", "start"),
    "admittance": ("tau_ext", "mass", "damping"),
}
KINDS = tuple(KIND_FIELDS)
# A desired base trajectory: t (s) -> (r, rd, rdd), 3 entries each.
BaseTrajectory = typing.Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


# ---------------------------------------------------------------------------------
# Trajectories: smooth functions t -> (r, rd, rdd), world frame.


def quintic_step(t: float, duration: float) -> tuple[float, float, float]:
    """0 -> 1 over [0, duration] with zero velocity and acceleration at both ends.

    Returns (s, ds/dt, d^2s/dt^2); duration (s) must be > 0.
    """
    if t <= 0:
        return 0.0, 0.0, 0.0
    if t >= duration:
        return 1.0, 0.0, 0.0
    x = t / duration
    return (10 * x**3 - 15 * x**4 + 6 * x**5,
            (30 * x**2 - 60 * x**3 + 30 * x**4) / duration,
            (60 * x - 180 * x**2 + 120 * x**3) / duration**2)


@dataclasses.dataclass(frozen=True)
class PointToPoint:
    """From rest at 0 to rest at goal (x, y, theta) (m, m, rad) in `duration` s, after
    a pause of `start` s. Twice continuously differentiable (a quintic step)."""

    goal: tuple[float, float, float]
    duration: float = 3.0
    start: float = 0.5

    def __call__(self, t):
        s, sd, sdd = quintic_step(t - self.start, self.duration)
        goal = np.asarray(self.goal, dtype=float)
        return goal * s, goal * sd, goal * sdd

    def final(self) -> np.ndarray:
        """The pose the trajectory comes to rest at."""
        return np.asarray(self.goal, dtype=float)


@dataclasses.dataclass(frozen=True)
class Circle:
    """Circle of `radius` (m) through the origin, started from rest along +x.

    The angular speed along the circle ramps up smoothly (a quintic step) over `ramp`
    s to speed / radius (speed in m/s); theta turns at `yaw_ratio` times that angular
    speed. Twice continuously differentiable; it never comes to rest.
    """

    radius: float = 1.0
    speed: float = 0.4
    ramp: float = 2.0
    yaw_ratio: float = 0.5

    def __call__(self, t):
        rate = self.speed / self.radius
        if t <= 0:
            phase, phase_rate, phase_accel = 0.0, 0.0, 0.0
        elif t < self.ramp:
            x = t / self.ramp
            step, step_rate, _ = quintic_step(t, self.ramp)
            phase = rate * self.ramp * (2.5 * x**4 - 3 * x**5 + x**6)
            phase_rate, phase_accel = rate * step, rate * step_rate
        else:
            phase = rate * (self.ramp / 2 + t - self.ramp)
            phase_rate, phase_accel = rate, 0.0
        R = self.radius
        r = [R * math.sin(phase), R * (1 - math.cos(phase)), self.yaw_ratio * phase]
        rd = [R * math.cos(phase) * phase_rate, R * math.sin(phase) * phase_rate,
              self.yaw_ratio * phase_rate]
        rdd = [-R * math.sin(phase) * phase_rate**2 + R * math.cos(phase) * phase_accel,
               R * math.cos(phase) * phase_rate**2 + R * math.sin(phase) * phase_accel,
               self.yaw_ratio * phase_accel]
        return np.array(r), np.array(rd), np.array(rdd)

    def final(self) -> None:
        """None: a circle keeps going."""
        return None


@dataclasses.dataclass(frozen=True)
class FigureEightThereAndBack:
    """A figure eight (x = a sin p, y = b sin 2p, theta = c sin p; m, m, rad) run
    forwards, then backwards along the same path: the direction of motion reverses
    at p = 2 pi, t = `period` s, and the platform is back at rest at the origin at
    t = 2 `period`.

    The path parameter p = pi (1 - cos(pi t / period)) has continuous position and
    velocity; its acceleration steps at t = 0 and t = 2 period (bounded, fed forward).
    """

    a: float = 0.6
    b: float = 0.3
    c: float = 0.3
    period: float = 8.0

    def initial_direction(self) -> list[float]:
        """Direction of the first motion (x, y, theta): where the wheels should point."""
        return [self.a, 2 * self.b, self.c]

    def __call__(self, t):
        if 0 < t < 2 * self.period:
            w = math.pi / self.period
            p = math.pi * (1 - math.cos(w * t))
            pd = math.pi * w * math.sin(w * t)
            pdd = math.pi * w**2 * math.cos(w * t)
        else:
            p, pd, pdd = 0.0, 0.0, 0.0
        path = np.array([self.a * math.sin(p), self.b * math.sin(2 * p), self.c * math.sin(p)])
        tangent = np.array([self.a * math.cos(p), 2 * self.b * math.cos(2 * p),
                            self.c * math.cos(p)])
        curvature = np.array([-self.a * math.sin(p), -4 * self.b * math.sin(2 * p),
                              -self.c * math.sin(p)])
        return path, tangent * pd, curvature * pd**2 + tangent * pdd

    def final(self) -> np.ndarray:
        return np.zeros(3)


@dataclasses.dataclass(frozen=True)
class RotationAboutPoint:
    """Turns the platform by `angle` (rad) about a point (m) fixed in the world and in
    the body, in `duration` s after a pause of `start` s (a quintic step in theta)."""

    point: tuple[float, float]
    angle: float = math.pi / 2
    duration: float = 4.0
    start: float = 0.5

    def __call__(self, t):
        s, sd, sdd = quintic_step(t - self.start, self.duration)
        theta, theta_d, theta_dd = self.angle * s, self.angle * sd, self.angle * sdd
        c, sn = math.cos(theta), math.sin(theta)
        p_B = np.asarray(self.point, dtype=float)
        p_W = np.array([c * p_B[0] - sn * p_B[1], sn * p_B[0] + c * p_B[1]])
        perp = np.array([-p_W[1], p_W[0]])
        position = p_B - p_W  # keeps the body point at p_B in the world
        velocity = -theta_d * perp
        accel = -theta_dd * perp + theta_d**2 * p_W
        return (np.r_[position, theta], np.r_[velocity, theta_d],
                np.r_[accel, theta_dd])

    def final(self) -> np.ndarray:
        return self(self.start + self.duration + 1.0)[0]


# ---------------------------------------------------------------------------------
# The scenario section.


@dataclasses.dataclass
class BaseTrajectoryConfig:
    """The desired base motion of a platform-only study (``base_trajectory:``).

    Only the fields of the chosen kind are read (and validated); see KIND_FIELDS.

    Attributes:
        kind: one of none (no base trajectory: a whole-body study), point_to_point,
            circle, figure_eight, rotation_about_point, admittance.
        goal: point_to_point: the final pose (x, y, theta) (m, m, rad).
        duration: point_to_point, rotation_about_point: length of the move (s).
        start: point_to_point, rotation_about_point: pause before the move (s).
        radius: circle: radius (m).
        speed: circle: speed along the circle once ramped up (m/s).
        ramp: circle: time to ramp the speed up from rest (s).
        yaw_ratio: circle: heading rate per angular rate along the circle.
        a, b, c: figure_eight: amplitudes of x (m), y (m) and theta (rad).
        period: figure_eight: time for the forward run; as long again back (s).
        point: rotation_about_point: the point (x, y) turned about, body frame (m).
        angle: rotation_about_point: the turn (rad).
        tau_ext: admittance: the constant external force (f_x, f_y, tau_z) on the
            admittance, world frame (N, N, Nm).
        mass: admittance: diagonal of M_adm (kg, kg, kg m^2).
        damping: admittance: diagonal of D_adm (kg/s, kg/s, kg m^2/s).
        settle: time after which the wheels count as converged: the run's
            ``tracking_error_max_converged`` covers t >= settle only (s).
    """

    kind: str = "none"
    goal: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    duration: float = 3.0
    start: float = 0.5
    radius: float = 1.0
    speed: float = 0.4
    ramp: float = 2.0
    yaw_ratio: float = 0.5
    a: float = 0.6
    b: float = 0.3
    c: float = 0.3
    period: float = 8.0
    point: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    angle: float = math.pi / 2
    tau_ext: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    mass: list[float] = dataclasses.field(default_factory=lambda: [30.0, 30.0, 10.0])
    damping: list[float] = dataclasses.field(default_factory=lambda: [60.0, 60.0, 20.0])
    settle: float = 2.0

    def validate(self, name: str = "base_trajectory") -> "BaseTrajectoryConfig":
        """Raises ConfigError naming the first bad field and its value.

        Refuses parameters that would make r_des step in position or velocity (a
        zero-length move, a zero ramp, a move already under way at t = 0).
        """
        if self.kind not in KINDS:
            raise ConfigError(f"{name}.kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        _require_finite_number(self.settle, f"{name}.settle")
        if self.settle < 0:
            raise ConfigError(f"{name}.settle must be >= 0, got {self.settle!r}")
        kind = self.kind
        if kind in ("point_to_point", "rotation_about_point"):
            if kind == "point_to_point":
                require_finite_vector(self.goal, f"{name}.goal", size=3)
            else:
                require_finite_vector(self.point, f"{name}.point", size=2)
                _require_finite_number(self.angle, f"{name}.angle")
            _require_smooth_time(self.duration, f"{name}.duration",
                                 f"a {kind} move of zero duration steps the position")
            _require_finite_number(self.start, f"{name}.start")
            if self.start < 0:
                raise ConfigError(
                    f"{name}.start must be >= 0 (a move under way at t = 0 steps the "
                    f"position and velocity away from rest), got {self.start!r}")
        elif kind == "circle":
            require_positive(self.radius, f"{name}.radius")
            _require_finite_number(self.speed, f"{name}.speed")
            _require_smooth_time(self.ramp, f"{name}.ramp",
                                 "a circle without a ramp steps the velocity from rest")
            _require_finite_number(self.yaw_ratio, f"{name}.yaw_ratio")
        elif kind == "figure_eight":
            for field_name in ("a", "b", "c"):
                _require_finite_number(getattr(self, field_name), f"{name}.{field_name}")
            _require_smooth_time(self.period, f"{name}.period",
                                 "a figure eight of zero period steps the velocity")
        elif kind == "admittance":
            require_finite_vector(self.tau_ext, f"{name}.tau_ext", size=3)
            validate_admittance(self.mass, self.damping, field=name)
            if len(self.mass) != 3:
                raise ConfigError(
                    f"{name}.mass must have 3 entries (x, y, theta), got {len(self.mass)}: "
                    f"{self.mass!r}")
        return self

    def make_trajectory(self
                        ) -> PointToPoint | Circle | FigureEightThereAndBack | RotationAboutPoint:
        """The function t -> (r, rd, rdd) of this kind (not for none or admittance,
        which have none: the admittance is a system, see platform_runs)."""
        self.validate()
        if self.kind == "point_to_point":
            return PointToPoint(tuple(self.goal), self.duration, self.start)
        if self.kind == "circle":
            return Circle(self.radius, self.speed, self.ramp, self.yaw_ratio)
        if self.kind == "figure_eight":
            return FigureEightThereAndBack(self.a, self.b, self.c, self.period)
        if self.kind == "rotation_about_point":
            return RotationAboutPoint(tuple(self.point), self.angle, self.duration, self.start)
        raise ValueError(f"base_trajectory.kind {self.kind!r} is not a function of time")


def _require_finite_number(value, field):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{field} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ConfigError(f"{field} must be finite, got {value!r}")
    return number


def _require_smooth_time(value, field, why):
    """A duration > 0: without it the trajectory is not twice differentiable."""
    number = _require_finite_number(value, field)
    if number <= 0:
        raise ConfigError(
            f"{field} must be > 0 (r_des must be twice differentiable: {why}), got {value!r}")
    return number


# ---------------------------------------------------------------------------------
# The source system.


class BaseTrajectorySource(LeafSystem):
    """Outputs a desired base trajectory, a function of time only.

    .. pydrake_system::

        name: BaseTrajectorySource
        output_ports:
        - r_des
        - rd_des
        - rdd_des

    Args:
        trajectory: a function t -> (r, rd, rdd), 3 entries each (m, m, rad and their
            first and second time derivatives), e.g. BaseTrajectoryConfig's
            ``make_trajectory()``.
    """

    def __init__(self, trajectory: BaseTrajectory) -> None:
        LeafSystem.__init__(self)
        self._trajectory = trajectory
        self._ports = [
            self.DeclareVectorOutputPort(
                name, 3, functools.partial(self._calc, index),
                prerequisites_of_calc={self.time_ticket()})
            for index, name in enumerate(("r_des", "rd_des", "rdd_des"))
        ]

    def trajectory(self) -> BaseTrajectory:
        return self._trajectory

    def get_r_des_output_port(self) -> OutputPort:
        return self._ports[0]

    def get_rd_des_output_port(self) -> OutputPort:
        return self._ports[1]

    def get_rdd_des_output_port(self) -> OutputPort:
        return self._ports[2]

    def _calc(self, index, context, output):
        output.SetFromVector(self._trajectory(context.get_time())[index])
