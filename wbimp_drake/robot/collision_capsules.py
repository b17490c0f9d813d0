"""Self-collision capsules fitted to a model's own collision geometry.

For a stock URDF (TIAGo's): every ``<collision>`` element gets a capsule that
bounds it (a box by its corners, a cylinder by its rims, a sphere by its ball, a
mesh by its vertices): the axis is the principal axis of those points, the radius
the largest distance from it, and the segment as short as the ends allow. The
capsule sits on the moving body the link is welded to (the controllers' plants
merge welded links), in that body's frame, named after the link (``link:k`` for
its k-th element where it has several); one that a larger capsule of the same
body contains is left out. The pairs are the capsules of two moving bodies that
are not adjacent in the tree (one joint apart: their shapes touch at the joint by
design).

The toolkit's parser leaves collision elements out (robot/model_file.py), so they
are read here from the file itself: STL and OBJ meshes through trimesh, COLLADA
ones from their position arrays (in the file's unit; a node transform is refused,
the stock meshes have none).
"""

import functools
import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Body, BodyIndex

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import parsing
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import MODELS_PACKAGE, make_robot_plant, models_directory

# Points on a cylinder's rim, per end.
RIM_POINTS = 16
_POSITIONS = re.compile(r'<float_array\b[^>]*\bid="[^"]*positions?-array"[^>]*>([^<]*)<', re.IGNORECASE)
_UNIT = re.compile(r'<unit\b[^>]*\bmeter="([^"]+)"')


class FittedCapsule(NamedTuple):
    """A capsule fitted to one link's collision geometry, on the moving body it is
    welded to: the segment a-b (m, that body's frame) swept by ``radius`` (m)."""

    name: str  # the link's name
    body: str  # the moving body
    a: tuple
    b: tuple
    radius: float


def _numbers(text: str | None, count: int, default: float = 0.0) -> np.ndarray:
    values = np.array((text or "").split(), dtype=float)
    return values if values.size == count else np.full(count, default)


def _mesh_vertices(filename: str) -> np.ndarray:
    """A mesh file's vertices (m)."""
    path = Path(filename)
    if path.suffix.lower() == ".dae":
        text = path.read_text(encoding="utf-8", errors="replace")
        if "<matrix" in text or "<translate" in text or "<rotate" in text:
            raise ConfigError(f"robot.model: the collision mesh {filename!r} has node transforms, "
                              "which the capsule fit does not read")
        unit = _UNIT.search(text)
        arrays = [np.array(match.split(), dtype=float) for match in _POSITIONS.findall(text)]
        return np.concatenate(arrays).reshape((-1, 3)) * (float(unit.group(1)) if unit else 1.0)
    try:
        import trimesh  # optional: pip install wbimp-drake[robots]
    except ImportError:
        raise ConfigError(f"robot.model: reading the collision mesh {filename!r} needs trimesh "
                          "(pip install wbimp-drake[robots])") from None
    return np.asarray(trimesh.load_mesh(str(path)).vertices, dtype=float)


def _balls(geometry: ElementTree.Element, resolve: object) -> tuple[np.ndarray, float]:
    """(points (k, 3) in the collision element's frame, their radius) whose balls
    bound the element's shape."""
    box, cylinder, sphere, mesh = (geometry.find(tag) for tag in ("box", "cylinder", "sphere", "mesh"))
    if sphere is not None:
        return np.zeros((1, 3)), float(sphere.get("radius"))
    if box is not None:
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        return 0.5 * signs * _numbers(box.get("size"), 3), 0.0
    if cylinder is not None:
        radius, length = float(cylinder.get("radius")), float(cylinder.get("length"))
        angle = np.linspace(0.0, 2 * np.pi, RIM_POINTS, endpoint=False)
        rim = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
        return np.vstack([np.column_stack([rim, np.full(RIM_POINTS, z)]) for z in (-length / 2, length / 2)]), 0.0
    if mesh is not None:
        return _mesh_vertices(resolve(mesh.get("filename"))) * _numbers(mesh.get("scale"), 3, 1.0), 0.0
    return np.zeros((0, 3)), 0.0


def bounding_capsule(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(a, b, radius) of a capsule that contains every ball (centre, radius): along
    the centres' principal axis, the radius the largest reach from it, each end
    where the farthest ball just fits its cap."""
    mean = centres.mean(axis=0)
    axis = np.linalg.svd(centres - mean)[2][0] if len(centres) > 1 else np.array([0.0, 0.0, 1.0])
    along = (centres - mean) @ axis
    across = np.linalg.norm(centres - mean - np.outer(along, axis), axis=1)
    radius = float(np.max(across + radii))
    reach = np.sqrt(np.maximum((radius - radii) ** 2 - across ** 2, 0.0))
    low, high = float(np.min(along + reach)), float(np.max(along - reach))
    if low > high:  # every ball fits a sphere's cap at one point between
        low = high = 0.5 * (low + high)
    return mean + low * axis, mean + high * axis, radius


def _moving_ancestor(body: Body) -> Body:
    """The body itself, or the nearest one above it with a moving joint to its parent."""
    plant = body.GetParentPlant()
    while body.index() != plant.world_body().index():
        joint = next((plant.get_joint(index) for index in plant.GetJointIndices()
                      if plant.get_joint(index).child_body().index() == body.index()), None)
        if joint is None or joint.num_velocities() > 0:
            return body
        body = joint.parent_body()
    return body


def _model_file(config: RobotConfig) -> tuple[Path, object]:
    """(the model file, a function resolving a mesh reference in it to a path)."""
    package_map = parsing.make_parser(MultibodyPlant(time_step=0.0), config,
                                      {MODELS_PACKAGE: models_directory()}).package_map()
    path = (Path(package_map.ResolveUrl(config.model)) if config.model.startswith("package://")
            else Path(config.model).expanduser())

    def resolve(filename: str) -> str:
        if filename.startswith("package://"):
            return package_map.ResolveUrl(filename)
        return filename[len("file://"):] if filename.startswith("file://") else str(path.parent / filename)

    return path, resolve


def _element_balls(link: ElementTree.Element, resolve: object) -> list[tuple[np.ndarray, np.ndarray]]:
    """(points (k, 3) in the link's frame, radii) bounding each collision element."""
    found = []
    for collision in link.findall("collision"):
        geometry, origin = collision.find("geometry"), collision.find("origin")
        if geometry is None:
            continue
        X_LG = RigidTransform(RollPitchYaw(_numbers(None if origin is None else origin.get("rpy"), 3)),
                              _numbers(None if origin is None else origin.get("xyz"), 3))
        centres, radius = _balls(geometry, resolve)
        if centres.size:
            found.append((X_LG.multiply(centres.T).T, np.full(len(centres), radius)))
    return found


@functools.cache
def _fitted(config_yaml: str) -> tuple[tuple[FittedCapsule, ...], tuple[tuple[str, str], ...]]:
    config = yaml_load_typed(schema=RobotConfig, data=config_yaml)
    path, resolve = _model_file(config)
    if path.suffix.lower() != ".urdf":
        return (), ()
    plant = make_robot_plant(config)
    context = plant.CreateDefaultContext()
    capsules, owner = [], {}
    for link in ElementTree.parse(path).getroot().iter("link"):
        elements = _element_balls(link, resolve)
        if not elements or not plant.HasBodyNamed(link.get("name")):
            continue
        body = plant.GetBodyByName(link.get("name"))
        moving = _moving_ancestor(body)
        X_ML = plant.CalcRelativeTransform(context, moving.body_frame(), body.body_frame())
        for k, (points, radii) in enumerate(elements):
            a, b, radius = bounding_capsule(X_ML.multiply(points.T).T, radii)
            name = body.name() if len(elements) == 1 else f"{body.name()}:{k}"
            capsules.append(FittedCapsule(name, moving.name(), tuple(map(float, a)), tuple(map(float, b)), radius))
            owner[name] = moving
    capsules = _outermost(capsules)
    pairs = tuple((first.name, second.name) for i, first in enumerate(capsules)
                  for second in capsules[i + 1:]
                  if owner[first.name].index() != owner[second.name].index()
                  and not _adjacent(plant, owner[first.name], owner[second.name]))
    return tuple(capsules), pairs


def _contains(outer: FittedCapsule, inner: FittedCapsule) -> bool:
    """Whether ``inner`` lies in ``outer`` (both end balls do: a capsule is their hull)."""
    a, b = np.array(outer.a), np.array(outer.b)
    along = b - a
    for end in (np.array(inner.a), np.array(inner.b)):
        t = np.clip((end - a) @ along / (along @ along), 0.0, 1.0) if along @ along > 0 else 0.0
        if np.linalg.norm(end - a - t * along) + inner.radius > outer.radius:
            return False
    return True


def _outermost(capsules: list[FittedCapsule]) -> list[FittedCapsule]:
    """The capsules that no larger one of the same moving body contains, in their order."""
    by_size = sorted(capsules, key=lambda c: -(c.radius + np.linalg.norm(np.subtract(c.b, c.a))))
    kept = []
    for capsule in by_size:
        if not any(other.body == capsule.body and _contains(other, capsule) for other in kept):
            kept.append(capsule)
    return [capsule for capsule in capsules if capsule in kept]


def _adjacent(plant: MultibodyPlant, one: Body, other: Body) -> bool:
    """Whether the two moving bodies are one moving joint apart (welds in between)."""
    return _moving_parent(plant, one) == other.index() or _moving_parent(plant, other) == one.index()


def _moving_parent(plant: MultibodyPlant, body: Body) -> BodyIndex | None:
    joint = next((plant.get_joint(index) for index in plant.GetJointIndices()
                  if plant.get_joint(index).child_body().index() == body.index()), None)
    return None if joint is None else _moving_ancestor(joint.parent_body()).index()


def fitted_capsules(config: RobotConfig) -> tuple[tuple[FittedCapsule, ...], tuple[tuple[str, str], ...]]:
    """(capsules, pairs of capsule names) fitted to the robot's collision geometry."""
    return _fitted(yaml_dump_typed(config))
