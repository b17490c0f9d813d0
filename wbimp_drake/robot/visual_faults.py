"""Faults in a URDF's visual geometry, which no analysis needs: left out and reported.

The analysis reads inertias, joints and frames; the visuals only draw the robot in
a recording. So that a fault there never blocks a study, the URDF text the parser
gets is changed, line for line (Drake's diagnostics keep their line numbers):

- a ``<visual>`` whose mesh file does not exist is left out (it cannot be drawn);
- a ``<material>`` defined again with another colour, which Drake refuses
  ("Material ... was previously defined"), gets a name of its own, so each visual
  keeps the colour its file gives it.

Each change is one warning naming the link and the line.
"""

import re
from collections.abc import Callable
from pathlib import Path

_VISUAL = re.compile(r"<visual\b[^>]*?/>|<visual\b.*?</visual\s*>", re.DOTALL)
_MESH_FILENAME = re.compile(r'<mesh\b[^>]*?\bfilename\s*=\s*(["\'])(.*?)\1', re.DOTALL)
# A material with a body: a definition (a bare <material name="x"/> only refers to one).
_MATERIAL = re.compile(
    r'(<material\b[^>]*?\bname\s*=\s*)(["\'])([^"\']*)\2([^>]*?(?<!/)>)(.*?)</material\s*>', re.DOTALL)
_COLOR = re.compile(r'<color\b[^>]*?\brgba\s*=\s*["\']([^"\']*)["\']')
_TEXTURE = re.compile(r'<texture\b[^>]*?\bfilename\s*=\s*["\']([^"\']*)["\']')


def without_visual_faults(
    text: str, link_at_line: Callable[[int], str | None], mesh_file: Callable[[str], str | None]
) -> tuple[str, tuple[str, ...]]:
    """(the text without the visual faults, one warning per change).

    Args:
        text: the URDF text.
        link_at_line: the name of the link whose element holds a line of ``text``.
        mesh_file: a mesh reference's file path, or None where it cannot be told
            (an unknown package: the parser reports that itself).
    """
    warnings = []

    def line_of(position: int) -> int:
        return text.count("\n", 0, position) + 1

    def drop_missing_mesh(match: re.Match) -> str:
        mesh = _MESH_FILENAME.search(match.group(0))
        if mesh is None:
            return match.group(0)
        path = mesh_file(mesh.group(2))
        if path is None or Path(path).is_file():
            return match.group(0)
        line = line_of(match.start())
        warnings.append(
            f"line {line}: the visual of link {link_at_line(line)!r} is not drawn: no mesh "
            f"file {mesh.group(2)!r}"
        )
        return "\n" * match.group(0).count("\n")

    text = _VISUAL.sub(drop_missing_mesh, text)
    first_look, first_line = {}, {}

    def rename_redefined(match: re.Match) -> str:
        name, body = match.group(3), match.group(5)
        look = (tuple(_COLOR.findall(body)), tuple(_TEXTURE.findall(body)))
        line = line_of(match.start())
        if name not in first_look:
            first_look[name], first_line[name] = look, line
            return match.group(0)
        if look == first_look[name]:
            return match.group(0)
        renamed = f"{name}__line{line}"
        warnings.append(
            f"line {line}: material {name!r} of link {link_at_line(line)!r} was defined at "
            f"line {first_line[name]} with another colour; drawn as {renamed!r}"
        )
        return f"{match.group(1)}{match.group(2)}{renamed}{match.group(2)}{match.group(4)}{body}</material>"

    text = _MATERIAL.sub(rename_redefined, text)
    return text, tuple(warnings)
