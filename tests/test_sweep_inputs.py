"""The files a sweep variant reads (wbimp_drake/studies/sweep/inputs.py): the extends
chain, the model and its meshes in a fixed order with their SHA-256; texts made
independent of where those files are; the first change named."""

import hashlib
from pathlib import Path

from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.studies.sweep.inputs import InputFile, first_change, portable, variant_inputs

MODEL = Path(__file__).resolve().parents[1] / "models" / "linear3dof" / "linear3dof.urdf"


def write_model_with_meshes(folder):
    """The 3-DOF model with a visual mesh named relative to it and one by package://."""
    (folder / "meshes").mkdir(parents=True)
    (folder / "meshes" / "a.obj").write_text("v 0 0 0\n")
    (folder / "meshes" / "b.obj").write_text("v 1 0 0\n")
    (folder / "package.xml").write_text(
        '<package format="2"><name>mine</name><version>0.0.1</version>'
        "<description>x</description><maintainer email='a@b.c'>a</maintainer>"
        "<license>BSD</license></package>\n")
    text = MODEL.read_text()
    visual = ('<visual><geometry><mesh filename="meshes/a.obj"/></geometry></visual>'
              '<visual><geometry><mesh filename="package://mine/meshes/b.obj"/></geometry>'
              '</visual><visual><geometry><mesh filename="meshes/a.obj"/></geometry></visual>')
    text = text.replace("</inertial>", "</inertial>" + visual, 1)
    (folder / "robot.urdf").write_text(text)


def test_the_chain_model_and_meshes_in_order_with_their_checksums(tmp_path):
    write_model_with_meshes(tmp_path)
    (tmp_path / "parent.yaml").write_text("extends: linear3dof\nrobot:\n  model: robot.urdf\n")
    (tmp_path / "child.yaml").write_text("extends: parent.yaml\n")
    scenario = load_scenario(tmp_path / "child.yaml")
    files = variant_inputs(str(tmp_path / "child.yaml"), scenario)
    built_in = shipped_scenario("fig4_linear3dof.yaml")  # extends: linear3dof
    assert [(f.role, Path(f.path)) for f in files] == [
        ("scenario", tmp_path / "child.yaml"), ("extends", tmp_path / "parent.yaml"),
        ("extends", built_in.resolve()), ("model", tmp_path / "robot.urdf"),
        ("mesh", tmp_path / "meshes" / "a.obj"), ("mesh", tmp_path / "meshes" / "b.obj")]
    for f in files:
        assert f.sha256 == hashlib.sha256(Path(f.path).read_bytes()).hexdigest()


def test_a_preset_reads_its_built_in_model_only():
    from wbimp_drake.scenario.loading import preset

    files = variant_inputs("", preset("linear3dof"))
    assert [(f.role, Path(f.path).name) for f in files] == [("model", "linear3dof.urdf")]


def test_portable_texts_do_not_depend_on_where_the_files_are():
    here = [InputFile("scenario", "/a/base.yaml", "1"), InputFile("model", "/a/m/r.urdf", "2"),
            InputFile("package", "/a/m", "")]
    there = [InputFile("scenario", "/b/base.yaml", "1"), InputFile("model", "/b/m/r.urdf", "2"),
             InputFile("package", "/b/m", "")]
    text = "scenario: {s}\nmodel: {m}\npackages: {{x: {p}}}\n"
    a = text.format(s="/a/base.yaml", m="/a/m/r.urdf", p="/a/m")
    b = text.format(s="/b/base.yaml", m="/b/m/r.urdf", p="/b/m")
    assert portable(a, here) == portable(b, there) != portable(a, there)
    assert "<input 1>" in portable(a, here)  # the model whole, not its package's prefix


def test_the_first_change_is_named():
    before = [InputFile("scenario", "/a/s.yaml", "1"), InputFile("model", "/a/r.urdf", "2")]
    assert first_change(before, list(before)) is None
    edited = [before[0], InputFile("model", "/b/r.urdf", "3")]
    assert first_change(before, edited) == (
        "its model file '/b/r.urdf' changed since the sweep file was started")
    assert "is new since" in first_change(before, before + [InputFile("mesh", "/a/x", "4")])
    assert "is no longer read" in first_change(before, before[:1])
