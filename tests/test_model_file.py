"""wbimp_drake.robot.model_file: the URDF text the parser gets, and what it tells."""


import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.model_file import link_at_line, read_urdf

URDF = """<robot name="r">
  <link name="base">
    <inertial><mass value="2.5"/><inertia ixx="1" iyy="2" izz="3" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="meshes/base.obj"/></geometry></visual>
    <collision>
      <geometry><mesh filename="meshes/base.stl"/></geometry>
    </collision>
  </link>
  <link name="arm">
    <visual><geometry><mesh filename="package://pkg/arm.obj"/></geometry></visual>
    <collision/>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <limit effort="40" lower="-1" upper="1" velocity="1"/></joint>
  <joint name="j0" type="revolute"><limit effort="0"/></joint>
</robot>
"""


def _read(tmp_path, meshes=True, **kwargs):
    """URDF read from tmp_path, its package:// URLs under tmp_path/pkgs; with ``meshes``
    the visual meshes exist."""
    path = tmp_path / "r.urdf"
    path.write_text(URDF)
    if meshes:
        for mesh in (tmp_path / "meshes" / "base.obj", tmp_path / "pkgs" / "pkg" / "arm.obj"):
            mesh.parent.mkdir(parents=True, exist_ok=True)
            mesh.write_text("")
    packages = tmp_path / "pkgs"
    return read_urdf(path, resolve_url=lambda url: str(packages / url[len("package://"):]), **kwargs)


def test_collisions_go_and_every_line_stays_where_it_was(tmp_path):
    model = _read(tmp_path)
    assert model.changed
    assert "<collision" not in model.text
    assert model.text.count("\n") == URDF.count("\n")
    lines = model.text.splitlines()
    assert '<link name="arm">' in lines[8]


def test_mesh_paths_become_file_uris(tmp_path):
    model = _read(tmp_path)
    assert (tmp_path / "meshes" / "base.obj").resolve().as_uri() in model.text
    assert (tmp_path / "pkgs" / "pkg" / "arm.obj").as_uri() in model.text
    assert model.warnings == ()
    converted = _read(tmp_path, convert_mesh=lambda path: path.replace(".obj", ".gltf"))
    assert (tmp_path / "pkgs" / "pkg" / "arm.gltf").as_uri() in converted.text


def test_visuals_whose_mesh_is_missing_are_left_out_with_a_warning(tmp_path):
    model = _read(tmp_path, meshes=False)
    assert "<visual" not in model.text
    assert model.text.count("\n") == URDF.count("\n")
    assert model.warnings == (
        "line 4: the visual of link 'base' is not drawn: no mesh file 'meshes/base.obj'",
        "line 10: the visual of link 'arm' is not drawn: no mesh file 'package://pkg/arm.obj'",
    )


def test_a_material_defined_again_with_another_colour_is_renamed(tmp_path):
    path = tmp_path / "m.urdf"
    path.write_text(
        '<robot name="m">\n<link name="a"><visual><geometry><box size="1 1 1"/></geometry>\n'
        '<material name="c"><color rgba="1 0 0 1"/></material></visual></link>\n'
        '<link name="b"><visual><geometry><box size="1 1 1"/></geometry>\n'
        '<material name="c"><color rgba="0 0 1 1"/></material></visual></link>\n'
        '<link name="d"><visual><geometry><box size="1 1 1"/></geometry>\n'
        '<material name="c"><color rgba="1 0 0 1"/></material></visual></link>\n</robot>\n')
    model = read_urdf(path, resolve_url=None)
    assert model.text.count('name="c"') == 2 and model.text.count('name="c__line5"') == 1
    assert model.warnings == (
        "line 5: material 'c' of link 'b' was defined at line 3 with another colour; drawn as 'c__line5'",)


def test_limits_inertials_and_links_by_line(tmp_path):
    model = _read(tmp_path)
    assert model.effort_limits == {"j1": 40.0}
    assert model.inertials == {"base": (2.5, (1.0, 2.0, 3.0, 0.0, 0.0, 0.0))}
    assert model.link_lines == ((2, "base"), (9, "arm"))
    assert link_at_line(model, 1) is None
    assert link_at_line(model, 5) == "base"
    assert link_at_line(model, 12) == "arm"


def test_an_unchanged_file_and_bad_xml(tmp_path):
    plain = tmp_path / "plain.urdf"
    plain.write_text('<robot name="p"><link name="l"/></robot>')
    model = read_urdf(plain, resolve_url=None)
    assert not model.changed and model.text == plain.read_text()
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link></robot>")
    with pytest.raises(ConfigError, match=r"^robot.model '.*bad.urdf' is not valid XML: mismatched tag"):
        read_urdf(bad, resolve_url=None)


MIMICS = """<robot name="m">
  <joint name="a" type="revolute"/>
  <joint name="b" type="revolute">
    <mimic joint="a" multiplier="-0.5"
           offset="0.2"></mimic>
  </joint>
  <joint name="c" type="prismatic"><mimic joint="b"/></joint>
</robot>
"""


def test_mimics_are_read_and_left_out_of_the_text_the_parser_gets(tmp_path):
    path = tmp_path / "m.urdf"
    path.write_text(MIMICS)
    model = read_urdf(path, resolve_url=str)
    assert [(m.follower, m.leader, m.multiplier, m.offset) for m in model.mimics] == [
        ("b", "a", -0.5, 0.2), ("c", "b", 1.0, 0.0)]
    assert "<mimic" not in model.text and model.text.count("\n") == MIMICS.count("\n")


@pytest.mark.parametrize("mimic", ['<mimic multiplier="2"/>', '<mimic joint="a" offset="nan"/>',
                                   '<mimic joint="a" multiplier="x"/>'])
def test_a_mimic_without_a_leader_or_with_a_bad_number_is_refused(tmp_path, mimic):
    path = tmp_path / "m.urdf"
    path.write_text(f'<robot name="m"><joint name="b" type="revolute">{mimic}</joint></robot>')
    with pytest.raises(ConfigError, match=r"the <mimic> of joint 'b' needs a joint and finite multiplier"):
        read_urdf(path, resolve_url=str)
