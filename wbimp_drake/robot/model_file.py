"""A robot's model file as text: what the toolkit reads from it besides Drake's parser.

A stock ROS URDF carries collision meshes no study here uses (and Drake cannot
hull STL files), effort limits Drake drops without transmissions, and mesh
paths relative to the file. These helpers read the file once and prepare the
text the parser gets, keeping every line where it was so that Drake's
diagnostics still point at the right line of the original file.

Faults in what is only drawn never block the analysis (robot/visual_faults.py):
a visual whose mesh file is missing is left out, a material defined twice with
other colours is renamed; each is a warning.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable
from pathlib import Path

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import visual_faults

# A <collision> element, self-closing or not; newlines inside are kept on removal.
_COLLISION = re.compile(r"<collision\b[^>]*?/>|<collision\b.*?</collision\s*>", re.DOTALL)
_MESH_FILENAME = re.compile(r'(<mesh\b[^>]*?\bfilename\s*=\s*)(["\'])(.*?)\2', re.DOTALL)
# A <mimic> element: Drake makes it a coupler constraint, which a continuous plant
# cannot hold; the toolkit makes it a coupling instead (robot/mimic_joints.py).
_MIMIC = re.compile(r"<mimic\b[^>]*?/>|<mimic\b.*?</mimic\s*>", re.DOTALL)
_LINK_START = re.compile(r"<link\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"']")


@dataclasses.dataclass(frozen=True)
class ModelText:
    """The URDF text to parse, and what the toolkit learned from the file."""

    text: str
    changed: bool  # whether text differs from the file (then parse the string)
    effort_limits: dict[str, float]  # joint name -> the URDF's <limit effort> (> 0 only)
    # link name -> (mass, (ixx, iyy, izz, ixy, ixz, iyz)), the moments () without <inertia>
    inertials: dict[str, tuple[float, tuple[float, ...]]]
    link_lines: tuple[tuple[int, str], ...]  # (line number, link name) of each <link>, in order
    mimics: tuple[Mimic, ...] = ()  # Mimic of each <mimic>, in the file's order
    warnings: tuple[str, ...] = ()  # what was left out of the drawing, and why


@dataclasses.dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>``: q_follower = multiplier * q_leader + offset."""

    follower: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


def read_urdf(path: str | os.PathLike, resolve_url: Callable[[str], str],
              convert_mesh: Callable[[str], str | None] | None = None) -> ModelText:
    """Reads the URDF at ``path`` into a ModelText without collision geometry and
    without ``<mimic>`` elements (kept in ModelText.mimics).

    Args:
        path: the file.
        resolve_url: maps a ``package://`` URL to a file path (the parser's PackageMap).
        convert_mesh: None, or a function from a mesh file path to the path of a
            copy the visualizer can show (None where no copy is needed).
    """
    try:
        original = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(
            f"robot.model {str(path)!r} is not a text file (byte {error.start} is not UTF-8); "
            "a URDF is XML text"
        ) from None
    try:
        root = ElementTree.fromstring(original)
    except ElementTree.ParseError as error:
        raise ConfigError(f"robot.model {str(path)!r} is not valid XML: {error}") from None
    def blank(match: re.Match) -> str:
        return "\n" * match.group(0).count("\n")

    _refuse_inverted_limits(path, root)
    link_lines = _link_lines(original)
    text = _MIMIC.sub(blank, _COLLISION.sub(blank, original))
    text, warnings = visual_faults.without_visual_faults(
        text, lambda line: link_at_line_of(link_lines, line),
        lambda filename: _mesh_file(filename, Path(path).parent, resolve_url))

    def mesh_path(match: re.Match) -> str:
        filename = match.group(3)
        resolved = _mesh_file(filename, Path(path).parent, resolve_url)
        if convert_mesh is not None and resolved is not None:
            resolved = convert_mesh(resolved) or resolved
        if resolved is None:
            return match.group(0)
        # A model parsed from a string takes file:// URIs, not bare paths.
        uri = Path(resolved).resolve().as_uri()
        return f"{match.group(1)}{match.group(2)}{uri}{match.group(2)}"

    text = _MESH_FILENAME.sub(mesh_path, text)
    return ModelText(
        text=text,
        changed=text != original,
        effort_limits=_effort_limits(root),
        inertials=_inertials(root),
        link_lines=link_lines,
        mimics=_mimics(path, root),
        warnings=warnings,
    )


def _mesh_file(filename, folder, resolve_url):
    """The absolute path of a mesh reference, or None to leave it to the parser."""
    if filename.startswith("package://"):
        try:
            return str(Path(resolve_url(filename)))
        except RuntimeError:
            return None  # the parser reports the unknown package itself
    if filename.startswith("file://"):
        return filename[len("file://"):]
    if Path(filename).is_absolute():
        return filename
    if "://" in filename:
        return None
    return str((folder / filename).resolve())


def _effort_limits(root):
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None or joint.get("name") is None:
            continue
        try:
            effort = float(limit.get("effort", "0"))
        except ValueError:
            continue
        if effort > 0:
            limits[joint.get("name")] = effort
    return limits


def _mimics(path, root):
    mimics = []
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        name = joint.get("name")
        try:
            values = [float(mimic.get("multiplier", "1")), float(mimic.get("offset", "0"))]
        except ValueError:
            values = [float("nan")]
        if mimic.get("joint") is None or not all(map(math.isfinite, values)):
            raise ConfigError(
                f"robot.model {str(path)!r}: the <mimic> of joint {name!r} needs a joint and "
                f"finite multiplier and offset, got {dict(mimic.attrib)}"
            )
        mimics.append(Mimic(name, mimic.get("joint"), *values))
    return tuple(mimics)


def _inertials(root):
    inertials = {}
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        inertia = inertial.find("inertia")
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        try:
            moments = tuple(float(inertia.get(k, "0")) for k in keys) if inertia is not None else ()
            inertials[link.get("name")] = (float(mass.get("value")) if mass is not None else 0.0, moments)
        except (TypeError, ValueError):
            continue
    return inertials


def _link_lines(text):
    lines = []
    for number, line in enumerate(text.splitlines(), start=1):
        match = _LINK_START.search(line)
        if match:
            lines.append((number, match.group(1)))
    return tuple(lines)


def link_at_line(model_text: ModelText, line: int) -> str | None:
    """The link whose element holds ``line`` of the file (None before the first link)."""
    return link_at_line_of(model_text.link_lines, line)


def link_at_line_of(link_lines: tuple[tuple[int, str], ...], line: int) -> str | None:
    """The link of ``link_lines`` ((line, name), ...) whose element holds ``line``."""
    name = None
    for number, link in link_lines:
        if number > line:
            break
        name = link
    return name


def nonpositive_masses(model_text: ModelText) -> dict[str, float]:
    """Links whose <mass> is negative, or zero under a nonzero inertia (Drake then puts
    in about 1 kg), {link: mass}."""
    return {
        link: mass for link, (mass, moments) in model_text.inertials.items()
        if mass < 0 or (mass == 0 and any(moments))
    }


def _refuse_inverted_limits(path, root):
    """Refuses joints whose <limit lower> is above upper, all named (Drake asserts on the first)."""
    inverted = []
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is None or joint.get("type") not in ("revolute", "prismatic"):
            continue
        try:
            lower, upper = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
        except ValueError:
            continue
        if lower > upper:
            inverted.append(f"{joint.get('name')} [{lower:g}, {upper:g}]")
    if inverted:
        raise ConfigError(
            f"robot.model {str(path)!r}: joint limits with lower > upper: {'; '.join(inverted)}"
        )
