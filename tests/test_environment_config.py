"""Bad contact parameters: one line naming the field and the value, exit code 2, at
`wbimp run` and `wbimp polemap` (the checks of environment/config.py and
environment/builder.py)."""

import pytest

from test_bad_input import ROOT, check_refused
from wbimp_drake import Scenario
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import EnvironmentConfig, SurfaceConfig

FIG4 = "diagrams/fig4_linear3dof.yaml"
LINEAR = "diagrams/linear3dof_push.yaml"
WALL = ["--set", "environment.surface.stiffness=100", "--set", "environment.surface.point=[0.99, 0, 0]"]

CASES = [
    ([FIG4, "--set", "environment.surface.stiffness=-5"],
     "environment.surface.stiffness must be a finite number >= 0, got -5.0"),
    ([FIG4, "--set", "environment.surface.damping=-1", *WALL],
     "environment.surface.damping must be a finite number >= 0, got -1.0"),
    ([FIG4, *WALL, "--set", "environment.surface.point=[-1, 0, 0]"],
     "environment.surface.point [-1.0, 0.0, 0.0] puts the surface behind the robot: its base is 1 m past it"),
    ([FIG4, *WALL, "--set", "environment.surface.point=[1.5, 0, 0]"],
     "environment.surface.point [1.5, 0.0, 0.0] is out of the wiper's reach: the desired TCP is 0.5 m in front"),
    ([FIG4, *WALL, "--set", "environment.surface.normal=[0, 0, 0]"],
     "environment.surface.normal must be a non-zero vector, got [0.0, 0.0, 0.0]"),
    ([FIG4, *WALL, "--set", "environment.rest_state=magic"],
     "environment.rest_state must be one of none, reaction, base_spring, projection, got 'magic'"),
    ([FIG4, *WALL, "--set", "environment.rest_state=base_spring"],
     "environment.base_stiffness must have entries > 0 for rest_state base_spring, got []"),
    ([FIG4, *WALL, "--set", "environment.rest_state=base_spring", "--set", "environment.base_stiffness=[1, 2]"],
     "environment.base_stiffness must have one entry per base coordinate (1), got [1.0, 2.0]"),
    ([LINEAR, *WALL], "environment.surface.stiffness is 100.0 while a push acts"),
    ([FIG4, *WALL, "--set", "environment.wiping.lanes=2"],
     "environment.wiping needs environment.surface.size wider and taller than the wiper (0.2 m), got []"),
    (["diagrams/justin_window.yaml", "--set", "environment.wiping.wiper_radius=-0.1"],
     "environment.wiping.wiper_radius must be a finite number > 0, got -0.1"),
    (["diagrams/justin_window.yaml", "--set", "environment.surface.size=[1.6]"],
     "environment.surface.size must be empty or [width, height] > 0, got [1.6]"),
    (["diagrams/justin_window.yaml", "--set", "tcp_motion.displacement=[0, 0.1, 0]",
      "--set", "tcp_motion.duration=1.0"],
     "tcp_motion.displacement is [0.0, 0.1, 0.0] while environment.wiping plans the TCP's motion: "
     "a scenario wipes or moves the TCP, not both"),
    ([FIG4, *WALL, "--set", "environment.contact=hydro"],
     "environment.contact must be one of surface, point, got 'hydro'"),
    ([FIG4, *WALL, "--set", "environment.contact=point", "--set", "environment.surface.damping=1"],
     "environment.surface.damping is 1.0 with contact 'point'"),
    ([FIG4, *WALL, "--set", "environment.surface.dissipation=-1"],
     "environment.surface.dissipation must be a finite number >= 0, got -1.0"),
    (["diagrams/justin_window_point.yaml", "--set", "environment.pad_radius=0"],
     "environment.pad_radius must be a finite number > 0, got 0.0"),
    ([FIG4, *WALL, "--set", "momentum_observer.gain=10"],
     "environment.rest_state is 'reaction' while the momentum observer feeds the admittance"),
]


@pytest.mark.parametrize("args, expected", CASES)
def test_run_refuses_bad_contact(tmp_path, capsys, monkeypatch, args, expected):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "out"
    check_refused(capsys, ["run", *args, "--no-html", "--out", str(out)], out, expected)


def test_polemap_refuses_a_pane_behind_the_robot(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "out"
    check_refused(capsys, ["polemap", FIG4, *WALL, "--set", "environment.surface.point=[-1, 0, 0]",
                           "--out", str(out)], out, "puts the surface behind the robot")


def test_free_space_by_default():
    assert not Scenario().environment.is_active()


def test_a_table_top_above_the_base_is_not_behind_it():
    """Pressed along gravity, the surface is above the base: only the floor's
    directions say 'behind'."""
    config = EnvironmentConfig(surface=SurfaceConfig(point=[0.5, 0.0, 0.8], normal=[0.0, 0.0, -1.0],
                                                     stiffness=1000.0))
    config.validate()
    config.check_robot(p_base=[0.0, 0.0, 0.1], p_tcp_des=[0.5, 0.0, 0.79], num_base=3)
    with pytest.raises(ConfigError, match="out of the wiper's reach: the desired TCP is 0.01 m in front"):
        config.check_robot(p_base=[0.0, 0.0, 0.1], p_tcp_des=[0.5, 0.0, 0.81], num_base=3)
