"""How a model file becomes the plant the toolkit works on: the parser's policy.

A stock ROS URDF is taken as it is (docs/bring_your_own_robot.md):

- tags Drake does not support (``calibration``, ``safety_controller``,
  ``gazebo``, ``transmission``, joint friction, ...) are Drake's warnings, not
  errors: they are collected once per model, listed on stderr and in the run's
  summary;
- a physically invalid inertia is an error naming the link, unless
  ``robot.repair_inertias`` accepts Drake's nearest valid replacement, which is
  then reported with the values before and after;
- ``package://`` URIs resolve through ``robot.packages`` and the description
  packages installed in the Python environment (example-robot-data);
- collision geometry is not loaded: no study here has contact;
- a ``<mimic>`` joint is a coupling of the plant, not a Drake constraint
  (robot/mimic_joints.py); locking its leader locks it;
- ``robot.base`` mounts the model's root link on a planar joint to the world
  (in place of a weld to ``world``, robot/rerooting.py), and
  ``robot.locked_joints`` welds joints (wheels, head, fingers) at the posture: both in
  robot/joint_edits.py.
"""

import contextlib
import dataclasses
import difflib
import logging
import re
import sys
import sysconfig
from collections.abc import Iterable, Mapping
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import mimic_joints, model_file, rerooting
from wbimp_drake.robot.config import BASE_KINDS, RobotConfig

# Description packages the shipped scenarios use, and how to get them.
INSTALL_HINTS = {
    "example-robot-data": "install it: pip install 'wbimp-drake[robots]', or pip install example-robot-data",
}
_DIAGNOSTIC = re.compile(r"^(?P<file>.*?):(?P<line>\d+): (?:warning|error): (?P<text>.*)$", re.DOTALL)


@dataclasses.dataclass(frozen=True)
class LoadReport:
    """What the parser said about a model, and what the toolkit changed on loading."""

    model: str
    warnings: tuple[str, ...] = ()  # Drake's warnings, one line each, with a count when repeated
    repaired_inertias: tuple[dict, ...] = ()  # {link, before: {mass, inertia}, after: {...}}
    effort_limits: dict[str, float] = dataclasses.field(default_factory=dict)  # the URDF's, by joint
    locked_joints: tuple[tuple[str, float], ...] = ()  # (joint name, value) of robot.locked_joints
    mimics: tuple[model_file.Mimic, ...] = ()  # the URDF's <mimic>s, couplings of the plant
    # name -> (value, lower, upper)
    locked_limits: dict[str, tuple[float, float, float]] = dataclasses.field(default_factory=dict)
    nonpositive_masses: dict[str, float] = dataclasses.field(default_factory=dict)  # link -> its <mass> <= 0

    def lines(self) -> list[str]:
        """The report as lines of text, for stderr."""
        lines = [f"{self.model}: {warning}" for warning in self.warnings]
        for repair in self.repaired_inertias:
            lines.append(
                f"{self.model}: repaired the inertia of link {repair['link']!r}: "
                f"{_format_inertia(repair['before'])} -> {_format_inertia(repair['after'])}"
            )
        return lines


_REPORTS = {}  # model -> the LoadReport of its last load, printed on stderr once


def load_report(config: RobotConfig) -> LoadReport | None:
    """The LoadReport of the last load of ``config.model`` in this process (None before)."""
    return _REPORTS.get(config.model)


def record_locked_joints(config: RobotConfig, locked: Iterable[tuple[str, float]],
                         limits: dict[str, tuple[float, float, float]]) -> None:
    """Adds what robot/joint_edits.py locked to the last LoadReport of ``config.model``."""
    if config.model in _REPORTS:
        _REPORTS[config.model] = dataclasses.replace(
            _REPORTS[config.model], locked_joints=tuple(locked), locked_limits=limits)


def model_load_summary(config: RobotConfig) -> dict:
    """{"model_load": ...} for a run's summary when the parser warned or inertias
    were repaired, else {} (a clean model adds nothing)."""
    report = load_report(config)
    if report is None or not (report.warnings or report.repaired_inertias):
        return {}
    return {"model_load": {
        "warnings": list(report.warnings),
        "repaired_inertias": list(report.repaired_inertias),
        "locked_joints": [name for name, _ in report.locked_joints],
    }}


def close_matches(name: str, candidates: Iterable[str], what: str) -> str:
    """`` (closest <what>s: a, b)``, or the whole list when none is close."""
    candidates = sorted(set(candidates))
    matches = difflib.get_close_matches(name, candidates, n=5, cutoff=0.5)
    if matches:
        return f" (closest {what}s: {', '.join(matches)})"
    shown = ", ".join(candidates[:30]) + (", ..." if len(candidates) > 30 else "")
    return f" ({what}s: {shown})"


def installed_packages() -> dict[str, str]:
    """Description packages installed in the Python environment, {name: folder}.

    Packages installed with cmeel (example-robot-data) live under
    site-packages/cmeel.prefix/share/<name>/ with a package.xml.
    """
    found = {}
    for key in ("purelib", "platlib"):
        share = Path(sysconfig.get_paths()[key]) / "cmeel.prefix" / "share"
        if share.is_dir():
            for package_xml in sorted(share.glob("*/package.xml")):
                found.setdefault(package_xml.parent.name, str(package_xml.parent))
    return found


def make_parser(plant: MultibodyPlant, config: RobotConfig,
                builtin_packages: Mapping[str, str | Path]) -> Parser:
    """A Parser for ``plant`` that resolves built-in, scenario and installed packages."""
    parser = Parser(plant)
    package_map = parser.package_map()
    for name, folder in builtin_packages.items():
        package_map.Add(name, str(folder))
    for name, folder in config.packages.items():
        path = Path(folder).expanduser()
        if not path.is_dir():
            raise ConfigError(f"robot.packages[{name!r}]: no such folder {folder!r}")
        if package_map.Contains(name):
            package_map.Remove(name)
        package_map.Add(name, str(path.resolve()))
    for name, folder in installed_packages().items():
        if not package_map.Contains(name):
            package_map.Add(name, folder)
    return parser


@contextlib.contextmanager
def _drake_messages():
    """Collects what Drake logs while parsing instead of printing it."""
    messages = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    logger = logging.getLogger("drake")
    handler, propagate = Collect(level=logging.WARNING), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def parse_model(plant: MultibodyPlant, config: RobotConfig,
                builtin_packages: Mapping[str, str | Path],
                ) -> tuple[list[ModelInstanceIndex], LoadReport]:
    """Parses ``config.model`` into ``plant`` (not finalized) with the policy above.

    Returns (model instances, LoadReport).
    """
    parser = make_parser(plant, config, builtin_packages)
    path = _model_path(parser, config)
    package_xml = _enclosing_package_xml(path)
    if package_xml is not None:
        try:
            parser.package_map().AddPackageXml(str(package_xml))
        except RuntimeError:
            pass  # its name is already mapped (robot.packages wins)
    text = None
    if path.suffix.lower() == ".urdf":
        convert = None
        if plant.geometry_source_is_registered():
            from wbimp_drake.output.mesh_cache import viewable_mesh

            convert = viewable_mesh
        text = model_file.read_urdf(path, parser.package_map().ResolveUrl, convert)
    with _drake_messages() as messages:
        try:
            if text is not None and text.changed:
                instances = parser.AddModelsFromString(text.text, "urdf")
            else:
                instances = parser.AddModels(file_name=str(path))
        except RuntimeError as error:
            raise _parse_error(config, error, path) from None
    warnings, invalid_links = _sort_messages(messages, text, path)
    repaired = _repair_inertias(plant, config, invalid_links, text)
    mimics = text.mimics if text is not None else ()
    rerooted = rerooting.rerooting_lines(plant, config) if config.base.kind in BASE_KINDS else ()
    report = LoadReport(
        model=config.model,
        warnings=(text.warnings if text is not None else ()) + warnings
        + mimic_joints.mimic_lines(mimics) + rerooted,
        repaired_inertias=repaired,
        effort_limits=dict(text.effort_limits) if text is not None else {},
        mimics=mimics,
        nonpositive_masses=model_file.nonpositive_masses(text) if text is not None else {},
    )
    previous = _REPORTS.get(config.model)
    if previous is None or previous.lines() != report.lines():
        for line in report.lines():
            print(f"wbimp: {line}", file=sys.stderr)
    _REPORTS[config.model] = report
    return instances, report


def _model_path(parser, config):
    if config.model.startswith("package://"):
        try:
            return Path(parser.package_map().ResolveUrl(config.model))
        except RuntimeError as error:
            package = config.model[len("package://"):].split("/", 1)[0]
            hint = INSTALL_HINTS.get(package, "name its folder in robot.packages: {name: path}")
            raise ConfigError(
                f"robot.model {config.model!r}: {' '.join(str(error).split())} ({hint})"
            ) from None
    path = Path(config.model).expanduser()
    if not path.is_file():
        raise ConfigError(f"robot.model: no such file {config.model!r}")
    return path


def _named_file(message, path):
    """Drake's message with the file it parsed from a string named as the model file."""
    return message.replace("<literal-string>.urdf", str(path)).replace("<literal-string>", str(path))


def _parse_error(config, error, path):
    message = _named_file(" ".join(str(error).split()), path)
    hint = ""
    if "package" in message.lower() and "unknown" in message.lower():
        hint = " (name its folder in robot.packages: {name: path})"
    return ConfigError(f"robot.model {config.model!r} does not parse: {message}{hint}")


def _enclosing_package_xml(path, levels=5):
    """The package.xml of the ROS-style package holding ``path``, if any."""
    for folder in list(path.resolve().parents)[:levels]:
        candidate = folder / "package.xml"
        if candidate.is_file():
            return candidate
    return None


def _sort_messages(messages, text, path):
    """(distinct warnings with counts, links whose inertia Drake refused)."""
    counts, invalid_links = {}, []
    for message in messages:
        match = _DIAGNOSTIC.match(message)
        body = _named_file(" ".join((match.group("text") if match else message).split()), path)
        if "inertia matrix" in body or "CouldBePhysicallyValid" in body:
            link = None
            if match and text is not None:
                link = model_file.link_at_line(text, int(match.group("line")))
            invalid_links.append(link or body)
            continue
        counts[body] = counts.get(body, 0) + 1
    warnings = tuple(
        body if count == 1 else f"{body} ({count} times)" for body, count in counts.items()
    )
    return warnings, invalid_links


def _repair_inertias(plant, config, invalid_links, text):
    if not invalid_links:
        return ()
    if not config.repair_inertias:
        links = list(dict.fromkeys(invalid_links))
        named = f"link {links[0]!r} has" if len(links) == 1 else (
            f"links {', '.join(repr(link) for link in links)} have")
        raise ConfigError(
            f"robot.model {config.model!r}: {named} a physically invalid inertia (not "
            "positive or failing the triangle inequality); set robot.repair_inertias: true "
            "to replace each with the nearest valid one Drake offers"
        )
    repaired = []
    for link in dict.fromkeys(invalid_links):
        if not plant.HasBodyNamed(link):
            raise ConfigError(f"robot.model {config.model!r}: {link}")
        body = plant.GetBodyByName(link)
        mass, moments = text.inertials.get(link, (float("nan"), ()))
        after = body.default_rotational_inertia()
        I = after.CopyToFullMatrix3()
        repaired.append({
            "link": link,
            "before": {"mass": mass, "inertia": list(moments)},
            "after": {
                "mass": body.default_mass(),
                "inertia": [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]],
            },
        })
    return tuple(repaired)


def _format_inertia(values):
    inertia = ", ".join(f"{v:.3g}" for v in values["inertia"])
    return f"m = {values['mass']:.3g} kg, (ixx, iyy, izz, ixy, ixz, iyz) = ({inertia})"
