import os

import pytest
from hypothesis import HealthCheck, settings

import planar_arm
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants

# Deterministic runs: numba compiles on first use, in the foreground, as the fast path
# asks (common/jit_cache.py). test_jit_cache.py and test_warm_up.py test the tiers of
# the default mode, in processes and caches of their own.
os.environ["WBIMP_NUMBA_BACKGROUND"] = "0"

settings.register_profile(
    "default",
    deadline=None,
    max_examples=40,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", deadline=None, max_examples=400)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def arm_robot(tmp_path_factory):
    """The symbolic-model robot of tests/planar_arm.py, as the controllers' RobotPlants."""
    path = planar_arm.write_urdf(tmp_path_factory.mktemp("planar_arm"))
    return RobotPlants(
        RobotConfig(
            model=path,
            base_joints=["base_planar"],
            tcp_frame="tcp",
            posture=[0.0, 0.0, 0.0, 0.3, -0.4],
        )
    )


@pytest.fixture(scope="session")
def linear3dof_sweep():
    """The default scenario's 3-DOF linear robot loop (tests/linear3dof_analytic.py) at
    its nominal posture, as an AdmittanceSweep (loop, context, pole filter). Shared:
    a test that moves the state works on a clone of the context."""
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
    from wbimp_drake.scenario.schema import Scenario

    return AdmittanceSweep(Scenario())


def is_png(path):
    """Whether ``path`` holds a non-trivial PNG image."""
    data = path.read_bytes()
    return len(data) > 1000 and data.startswith(b"\x89PNG\r\n\x1a\n")


@pytest.fixture
def closed_figures(monkeypatch):
    """The matplotlib figures closed during a test (the output modules close each
    figure they save), kept for inspecting their axes."""
    import matplotlib.pyplot as plt

    closed = []
    close = plt.close

    def keep(figure=None):
        closed.append(figure)
        close(figure)

    monkeypatch.setattr(plt, "close", keep)
    return closed
