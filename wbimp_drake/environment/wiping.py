"""Wiping a pane: the desired TCP's meander over it (planned in the TCP's Cartesian
space only) and what a run in contact reports of it: the share of the pane wiped and
the base's path (docs/contact.md)."""

import numpy as np

from pydrake.polynomial import Polynomial
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial
from scipy.spatial import cKDTree

from wbimp_drake.control.tcp_commands import MINIMUM_JERK_COEFFICIENTS
from wbimp_drake.environment.config import EnvironmentConfig, SurfaceConfig, WipingConfig

# The grid's cell (m) over the pane for the share wiped.
COVERAGE_CELL = 0.01


def meander_corners(surface: SurfaceConfig, wiping: WipingConfig, start: np.ndarray) -> np.ndarray:
    """The desired TCP's corners (k x 3, m, world frame): ``start`` (the desired TCP at
    the start), then the lanes from the pane's top, alternately left to right and back,
    each inset by the wiper's radius from the pane's edges, at ``start``'s depth along
    the normal (behind the surface by the pressing depth)."""
    u, v = surface.axes()
    normal = surface.unit_normal()
    point = np.asarray(surface.point, dtype=float)
    start = np.asarray(start, dtype=float)
    depth = normal @ (start - point)
    half = surface.half_size() - wiping.wiper_radius
    heights = np.linspace(half[1], -half[1], wiping.lanes) if wiping.lanes > 1 else np.zeros(1)
    corners = [start]
    for lane, height in enumerate(heights):
        ends = (-half[0], half[0]) if lane % 2 == 0 else (half[0], -half[0])
        corners += [point + depth * normal + across * u + height * v for across in ends]
    return np.array(corners)


def meander_breaks(corners: np.ndarray, wiping: WipingConfig) -> np.ndarray:
    """The times (s) the desired TCP is at each corner: each segment at the mean speed."""
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    return wiping.start + np.r_[0.0, np.cumsum(lengths / wiping.speed)]


def meander_end(environment: EnvironmentConfig, start: np.ndarray) -> float:
    """When the meander from ``start`` (m) ends (s)."""
    corners = meander_corners(environment.surface, environment.wiping, start)
    return float(meander_breaks(corners, environment.wiping)[-1])


def meander_source(start_pose: np.ndarray, environment: EnvironmentConfig) -> TrajectorySource:
    """The desired TCP pose (position, quaternion w x y z) along the meander as a
    TrajectorySource (scalar-convertible): the orientation of ``start_pose``, the
    position on a minimum-jerk segment between consecutive corners (at rest at each)."""
    start_pose = np.asarray(start_pose, dtype=float)
    corners = meander_corners(environment.surface, environment.wiping, start_pose[:3])
    breaks = meander_breaks(corners, environment.wiping)

    def constant(position: np.ndarray) -> np.ndarray:
        return np.array([[Polynomial(value)] for value in np.r_[position, start_pose[3:]]], dtype=object)

    segments, times = [constant(corners[0])], [0.0]
    for k in range(len(corners) - 1):
        duration, step = breaks[k + 1] - breaks[k], corners[k + 1] - corners[k]
        scaled = [c / duration**j for j, c in enumerate(MINIMUM_JERK_COEFFICIENTS)]
        path = [Polynomial(np.r_[corners[k][i], np.multiply(scaled[1:], step[i])]) for i in range(3)]
        segments.append(np.array([[p] for p in path] + [[Polynomial(q)] for q in start_pose[3:]], dtype=object))
        times.append(breaks[k])
    segments.append(constant(corners[-1]))
    times += [breaks[-1], breaks[-1] + 1.0]
    if times[1] <= 0.0:  # the wiping starts at t = 0: no constant piece before it
        segments, times = segments[1:], times[1:]
    return TrajectorySource(PiecewisePolynomial(segments, times))


def wiped_share(surface: SurfaceConfig, wiper_radius: float, contact_points: np.ndarray) -> float:
    """The share of the pane's grid cells (COVERAGE_CELL) whose centre lies within
    ``wiper_radius`` (m) of a point of ``contact_points`` (n x 3, m, world frame: the
    TCP's path while in contact)."""
    half = surface.half_size()
    counts = np.maximum(np.ceil(2 * half / COVERAGE_CELL).astype(int), 1)
    across, up = (np.linspace(-h, h, n, endpoint=False) + h / n for h, n in zip(half, counts))
    cells = np.stack(np.meshgrid(across, up), axis=-1).reshape(-1, 2)
    if not len(contact_points):
        return 0.0
    u, v = surface.axes()
    offset = np.asarray(contact_points, dtype=float) - np.asarray(surface.point, dtype=float)
    distance, _ = cKDTree(np.c_[offset @ u, offset @ v]).query(cells, distance_upper_bound=wiper_radius)
    return float(np.mean(np.isfinite(distance)))


def wiping_summary(environment: EnvironmentConfig, tcp_position: np.ndarray, touching: np.ndarray,
                   base_position: np.ndarray) -> dict[str, float]:
    """What a wiping run adds to its summary: ``pane_wiped_share`` (wiped_share of the
    TCP's path while ``touching``), the base's path length and its largest distance
    from its start along the floor (m; the base's first two coordinates), {} without
    wiping."""
    if not (environment.is_active() and environment.wiping.is_active()):
        return {}
    planar = np.asarray(base_position, dtype=float)[:, :2]
    return {
        "pane_wiped_share": wiped_share(environment.surface, environment.wiping.wiper_radius,
                                        np.asarray(tcp_position)[np.asarray(touching, dtype=bool)]),
        "base_path_length": float(np.sum(np.linalg.norm(np.diff(planar, axis=0), axis=1))),
        "base_travel_max": float(np.max(np.linalg.norm(planar - planar[0], axis=1))),
    }


def contact_line(summary: dict[str, float]) -> str:
    """One line of a run's contact figures (``wbimp run``'s printout), "" in free space."""
    if "contact_loss_time" not in summary:
        return ""
    parts = []
    if "contact_force_min" in summary:
        parts.append(f"contact force {summary['contact_force_min']:.3g}-{summary['contact_force_max']:.3g} N "
                     f"(mean {summary['contact_force_mean']:.3g})")
    if "force_in_band_share" in summary:
        parts.append(f"in band {100 * summary['force_in_band_share']:.1f} %")
    parts.append(f"contact lost {summary['contact_loss_time']:.3g} s")
    if "pane_wiped_share" in summary:
        parts.append(f"pane wiped {100 * summary['pane_wiped_share']:.1f} %")
        parts.append(f"base path {summary['base_path_length']:.2f} m (up to {summary['base_travel_max']:.2f} m away)")
    if "tcp_error_along_surface_max" in summary:
        parts.append(f"TCP error along the surface max {1000 * summary['tcp_error_along_surface_max']:.1f} mm")
    return ", ".join(parts)
