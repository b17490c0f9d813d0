"""The layout of tests/ mirrors wbimp_drake/, and library modules stay small.

A library module ``wbimp_drake/<room>/<name>.py`` is tested by
``tests/test_<name>.py``, ``tests/test_<room>_<name>.py`` or
``tests/test_<room singular>_<name>.py``, where <room> is the innermost folder
(``type12`` for ``platforms/type12/...``). ``TEST_MODULE_OF`` names the test
module where those names do not fit; each mapped test module really tests the
library module it is mapped from.
"""

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "wbimp_drake"
TESTS = Path(__file__).resolve().parent

MAX_LINES = 400
# A module over MAX_LINES carries a line starting with this, saying why.
OVER_LIMIT_COMMENT = re.compile(r"^# Over 400 lines because \S", re.MULTILINE)

TEST_MODULE_OF = {
    "platforms/type12/kinematics.py": "test_wheel_kinematics.py",
    "platforms/type12/systems.py": "test_platform_type12.py",
    # Tested end to end through `wbimp platform` (the module's only caller).
    "studies/platform_run.py": "test_platform_runs.py",
    "studies/whole_body_run.py": "test_simulation.py",
    "loop/recording.py": "test_simulation_recording.py",
    "output/files.py": "test_output_files.py",
    "__main__.py": "test_cli.py",
    # Tested through the commands that read their arguments (wbimp polemap, margins, tune).
    "scenario/command_line.py": "test_cli.py",
    "scenario/map_arguments.py": "test_cli.py",
    "studies/polemap_run.py": "test_cli.py",
    # Tested with the compiled simulation path they serve (kernels against numpy).
    "control/fast_controller.py": "test_fast_simulation.py",
    "control/loop_parts.py": "test_fast_simulation.py",
    "platforms/prescribed_base.py": "test_fast_simulation.py",
    "platforms/type12/velocity_law_kernels.py": "test_fast_simulation.py",
    # The reproduction sections' runs, tested with the systems they study.
    "studies/reproduce/observers.py": "test_momentum_observer.py",
    "studies/reproduce/maps.py": "test_reproduce_manifest.py",
    "studies/reproduce/shipped.py": "test_reproduce_manifest.py",
    # Tested with the AutoDiffXd controller whose derivatives it gives.
    "common/complex_step.py": "test_impedance_derivatives.py",
    # The robot section and the loaded robot, tested with the plants made from them.
    "robot/config.py": "test_robot_model.py",
    # The plant bias, tested with the base force solved from it.
    "robot/dynamics.py": "test_base_force.py",
    # The checks a bad robot meets, tested with the bad robots.
    "robot/joint_edits.py": "test_robot_parsing.py",
    "robot/mass_check.py": "test_bad_input_robots.py",
    "robot/posture_check.py": "test_bad_input_robots.py",
    "robot/tcp_check.py": "test_bad_input_robots.py",
    "robot/visual_faults.py": "test_bad_input_robots.py",
    # The run verdict's fit and prediction, tested with the verdict they serve.
    "analysis/decay.py": "test_run_verdict.py",
    "analysis/predicted_rate.py": "test_run_verdict.py",
    # The sweep the pole maps are computed on, tested with them.
    "analysis/admittance_sweep.py": "test_polemap.py",
    # The delay crossings, tested with the margin maps they give.
    "analysis/delay_crossings.py": "test_margins.py",
    # The held linearization, tested with the stack's maps that use it.
    "analysis/held_posture.py": "test_reproduce_stack.py",
    # The environment's wiring, tested with the loops it builds.
    "environment/builder.py": "test_contact.py",
    "output/contact_plots.py": "test_contact_maps.py",
}

# Mapped modules whose test drives them through the command line.
VIA_CLI = {"studies/platform_run.py", "studies/polemap_run.py", "scenario/command_line.py",
           "scenario/map_arguments.py"}


def _library_modules():
    return sorted(
        path.relative_to(PACKAGE).as_posix()
        for path in PACKAGE.rglob("*.py")
        if path.name != "__init__.py"
    )


def _singular(room):
    if room.endswith("ies"):
        return room[:-3] + "y"
    if room.endswith("s"):
        return room[:-1]
    return room


def candidate_test_modules(module):
    """The test module names the convention allows for ``module``."""
    parts = module.split("/")
    name = parts[-1][: -len(".py")]
    names = [f"test_{name}.py"]
    if len(parts) > 1:
        room = parts[-2]
        names += [f"test_{room}_{name}.py", f"test_{_singular(room)}_{name}.py"]
    if module in TEST_MODULE_OF:
        names.append(TEST_MODULE_OF[module])
    return names


def test_convention_names():
    assert candidate_test_modules("platforms/ideal.py") == [
        "test_ideal.py", "test_platforms_ideal.py", "test_platform_ideal.py"]
    assert "test_sweep_spec.py" in candidate_test_modules("studies/sweep/spec.py")
    assert "test_reproduce_manifest.py" in candidate_test_modules(
        "studies/reproduce/manifest.py")
    assert "test_robot_parsing.py" in candidate_test_modules("robot/parsing.py")
    assert "test_type12_builder.py" in candidate_test_modules(
        "platforms/type12/builder.py")
    assert candidate_test_modules("cli.py") == ["test_cli.py"]


def test_every_library_module_has_a_test_module():
    modules = _library_modules()
    assert len(modules) > 50
    untested = [m for m in modules
                if not any((TESTS / t).is_file() for t in candidate_test_modules(m))]
    assert untested == [], (
        f"{len(untested)} library modules without a test module: "
        + ", ".join(untested))


def test_mapping_names_real_modules_and_tests():
    modules = set(_library_modules())
    for module, test_module in TEST_MODULE_OF.items():
        assert module in modules, module
        assert (TESTS / test_module).is_file(), test_module
        source = (TESTS / test_module).read_text()
        dotted = "wbimp_drake." + module[: -len(".py")].replace("/", ".")
        package, _, name = dotted.rpartition(".")
        imported = dotted in source or f"from {package} import {name}" in source
        through_cli = module in VIA_CLI and "from wbimp_drake import cli" in source
        assert imported or through_cli, (
            f"{test_module} does not import {dotted}")


def _too_long(text):
    return len(text.splitlines()) > MAX_LINES and not OVER_LIMIT_COMMENT.search(text)


def test_the_line_limit_and_its_exception():
    body = "x = 1\n" * (MAX_LINES + 1)
    assert _too_long(body)
    assert not _too_long("# Over 400 lines because one table of constants\n" + body)
    assert not _too_long("x = 1\n" * MAX_LINES)


def test_no_library_module_is_over_400_lines_without_a_reason():
    too_long = []
    for module in _library_modules():
        text = (PACKAGE / module).read_text()
        if _too_long(text):
            too_long.append(f"{module} ({len(text.splitlines())} lines)")
    assert too_long == [], "modules over 400 lines: " + ", ".join(too_long)


def readme_layout_modules():
    """The library modules the README's layout block lists, as paths under wbimp_drake/
    (read from its indentation: two spaces a folder level)."""
    text = (PACKAGE.parent / "README.md").read_text()
    block = text[text.index("## Layout"):]
    start = block.index("```\nwbimp_drake/") + 4
    block = block[start : block.index("\n```", start)]
    folders, listed = [], set()
    for line in block.splitlines()[1:]:
        stripped = line.lstrip(" ")
        depth = (len(line) - len(stripped)) // 2 - 1
        if depth < 0:  # the folders after wbimp_drake/ (models/, diagrams/, ...)
            break
        name = re.split(r"\s", stripped, maxsplit=1)[0]
        folders = folders[:depth]
        if name.endswith("/"):
            folders.append(name[:-1])
        else:
            listed.add("/".join(folders + [name]))
    return listed


def test_the_readme_layout_lists_every_library_module():
    listed = readme_layout_modules()
    assert sorted(set(_library_modules()) - listed) == [], "modules the README's layout lacks"
    assert sorted(listed - set(_library_modules())) == [], "README lists modules that are gone"
