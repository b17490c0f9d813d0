"""The files a sweep variant reads, and the SHA-256 of their contents.

A variant reads its scenario file, every file that one ``extends:``, the robot's
model file and the meshes the model names (``package://`` URIs resolved as the
parser resolves them). The sweep file stores these checksums, so a resume whose
inputs changed is refused naming the file, and compares the texts it stores with
each input path replaced by its place in this list (:func:`portable`), so a sweep
whose folder moved still resumes.
"""

import dataclasses
import hashlib
import re
from pathlib import Path

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import Scenario

# A mesh reference: URDF <mesh filename="...">, SDFormat <uri>...</uri>.
_MESH_REFERENCES = (
    re.compile(r'<mesh\b[^>]*?\bfilename\s*=\s*(["\'])(?P<ref>.*?)\1', re.DOTALL),
    re.compile(r"<uri>\s*(?P<ref>[^<]*?)\s*</uri>"),
)


@dataclasses.dataclass(frozen=True)
class InputFile:
    """One file a variant reads: what it is to the variant, where, and its checksum."""

    role: str  # scenario, extends, model, mesh, package (a folder: no checksum)
    path: str  # absolute, as this process resolved it
    sha256: str

    def describe(self) -> str:
        return f"its {self.role} file {self.path!r}"


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    except OSError as error:
        raise ConfigError(f"cannot read {str(path)!r}: {error.strerror}") from None
    return digest.hexdigest()


def variant_inputs(scenario_path: str, scenario: Scenario) -> list[InputFile]:
    """The files the variant of ``scenario`` (resolved from ``scenario_path``; '' for
    a built-in scenario) reads, in a fixed order: scenario, extends chain, model, meshes."""
    paths = [("scenario", path) for path in _extends_chain(scenario_path)]
    if paths:
        paths[1:] = [("extends", path) for _, path in paths[1:]]
    model, package_map = _model_file(scenario.robot)
    paths.append(("model", model))
    paths += [("mesh", mesh) for mesh in _meshes(model, package_map)]
    files = [InputFile(role, str(path), file_sha256(path)) for role, path in paths]
    folders = sorted(str(Path(folder).expanduser().resolve())
                     for folder in scenario.robot.packages.values())
    return files + [InputFile("package", folder, "") for folder in folders]


def portable(text: str, inputs: list[InputFile]) -> str:
    """``text`` with each input's path replaced by ``<input i>`` (longest path first,
    so that a file inside a package folder is replaced whole)."""
    order = sorted(range(len(inputs)), key=lambda i: -len(inputs[i].path))
    for i in order:
        text = text.replace(inputs[i].path, f"<input {i}>")
    return text


def first_change(stored: list[InputFile], current: list[InputFile]) -> str | None:
    """A phrase naming the first input whose content or kind differs, or None."""
    for before, now in zip(stored, current):
        if before.role != now.role:
            return f"{now.describe()} was {before.describe()} when the file was started"
        if before.sha256 != now.sha256:
            return f"{now.describe()} changed since the sweep file was started"
    if len(current) > len(stored):
        return f"{current[len(stored)].describe()} is new since the sweep file was started"
    if len(stored) > len(current):
        return f"{stored[len(current)].describe()} is no longer read"
    return None


def _extends_chain(path):
    """The scenario file and the files it extends, nearest first."""
    from wbimp_drake.scenario.extends import extends_path
    from wbimp_drake.scenario.loading import built_in_scenarios, read_yaml_mapping

    chain = []
    while path:
        here = Path(path).resolve()
        if here in chain:
            break  # a cycle, refused by the loader
        chain.append(here)
        target = read_yaml_mapping(here).get("extends")
        path = extends_path(here, target, built_in_scenarios()) if target else None
    return chain


def _model_file(robot):
    """The model file's path and the package map that resolves its URIs (the parser's)."""
    from pydrake.multibody.plant import MultibodyPlant

    from wbimp_drake.robot.model import MODELS_PACKAGE, models_directory
    from wbimp_drake.robot.parsing import make_parser

    package_map = make_parser(MultibodyPlant(0.0), robot,
                              {MODELS_PACKAGE: models_directory()}).package_map()
    if robot.model.startswith("package://"):
        path = Path(package_map.ResolveUrl(robot.model))
    else:
        path = Path(robot.model).expanduser()
    path = path.resolve()
    for folder in list(path.parents)[:5]:  # the parser reads an enclosing package.xml
        if (folder / "package.xml").is_file():
            try:
                package_map.AddPackageXml(str(folder / "package.xml"))
            except RuntimeError:
                pass  # its name is already mapped
            break
    return path, package_map


def _meshes(model, package_map):
    """The mesh files the model names, as resolved, each once, in order of appearance."""
    text = Path(model).read_text(errors="replace")
    found = []
    for pattern in _MESH_REFERENCES:
        for match in pattern.finditer(text):
            path = _resolve(match.group("ref"), model.parent, package_map)
            if path is not None and path.is_file() and path not in found:
                found.append(path)
    return found


def _resolve(reference, folder, package_map):
    reference = reference.strip()
    if reference.startswith("package://") or reference.startswith("model://"):
        try:
            return Path(package_map.ResolveUrl(reference)).resolve()
        except RuntimeError:
            return None  # the parser reports an unknown package itself
    if reference.startswith("file://"):
        return Path(reference[len("file://"):]).resolve()
    if "://" in reference:
        return None
    return (folder / reference).resolve()
