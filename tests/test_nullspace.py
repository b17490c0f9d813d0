"""wbimp_drake.control.nullspace: the null-space tasks, and adding one without editing
the package.

The toy task below is what a new null-space task takes: one module's worth (its
NamedTuple of settings with ``from_config`` and ``is_active``, its torque registered
with ``nullspace_torque``) and one entry of ``impedance_config.NULLSPACE_TASKS``
(here monkeypatched). The controller then adds its torque, projected into the null
space of the TCP task, on the numpy, AutoDiffXd and compiled paths.
"""

from typing import NamedTuple

import numba
import numpy as np
import pytest

from pydrake.autodiffutils import ExtractValue, InitializeAutoDiff

from impedance_at_state import LawAtState
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control import impedance_config
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup
from wbimp_drake.control.nullspace import (
    NullspaceState,
    TorsoTask,
    nullspace_torque,
    tasks_torque,
    upper_indices,
)

M_ADM = np.array([2.0, 3.0, 1.5])


class ElbowSpring(NamedTuple):
    """A toy task: a spring pulling one arm joint towards zero."""

    joint: int  # position in y
    stiffness: float

    @classmethod
    def from_config(cls, model, nullspace):
        return cls(joint=int(upper_indices(model, ["elbow_pitch"], "toy")[0]), stiffness=7.0)

    def is_active(self):
        return True


@nullspace_torque(ElbowSpring)
def add_elbow_spring(task, state, tau0):
    tau0[task.joint] = tau0[task.joint] - task.stiffness * state.y[task.joint]
    return tau0


def _config():
    return ImpedanceConfig(translation_axes="x", stiffness=[200.0], joint_damping=[2.0, 3.0])


def _torques(arm_robot, x, autodiff=False):
    controller = WholeBodyImpedanceController(arm_robot, _config(), compiled=False)
    if autodiff:
        controller = controller.ToAutoDiffXd()
        x = InitializeAutoDiff(x).ravel()
    context = controller.CreateDefaultContext()
    controller.get_state_input_port().FixValue(context, x)
    controller.get_rdd_des_input_port().FixValue(context, np.zeros(3))
    controller.get_m_adm_input_port().FixValue(context, M_ADM)
    return np.concatenate([ExtractValue(controller.get_tau_virt_output_port().Eval(context)).ravel(),
                           ExtractValue(controller.get_tau_q_output_port().Eval(context)).ravel()])


def _projector(arm_robot, x):
    """N^T = I - J^T (J Mbar^-1 J^T)^-1 J Mbar^-1 by numpy, at state x."""
    at_state = LawAtState(arm_robot, _config(), x, m_adm=M_ADM)
    J, Mbar = at_state.task_jacobian(), at_state.inertia_bar()
    JMinv = J @ np.linalg.inv(Mbar)
    return np.eye(J.shape[1]) - J.T @ np.linalg.solve(JMinv @ J.T, JMinv)


@pytest.mark.parametrize("autodiff", [False, True])
def test_a_task_added_in_one_registry_line_acts_in_the_null_space(arm_robot, monkeypatch,
                                                                   autodiff):
    x = np.concatenate([[0.1, -0.2, 0.3, 0.5, -0.6], np.zeros(5)])
    monkeypatch.setattr(impedance_config, "NULLSPACE_TASKS", (TorsoTask,))
    # Constant damping and no task: the law does not read M_adm.
    without = _torques(arm_robot, x, autodiff)
    monkeypatch.setattr(impedance_config, "NULLSPACE_TASKS", (TorsoTask, ElbowSpring))
    setup = ImpedanceLawSetup.from_config(arm_robot.model, _config())
    assert setup.has_nullspace_tasks and setup.uses_mbar
    assert isinstance(setup.nullspace_tasks[1], ElbowSpring)
    added = _torques(arm_robot, x, autodiff)
    tau_toy = np.zeros(5)
    tau_toy[4] = -7.0 * x[4]  # the elbow is y[4]
    expected = _projector(arm_robot, x) @ tau_toy
    assert np.abs(expected[:3]).max() > 0.1  # the projection moves part of it to the base
    np.testing.assert_allclose(added - without, expected, rtol=1e-10, atol=1e-10)


def test_a_task_added_runs_compiled(arm_robot, monkeypatch):
    """The step kernel compiles with the toy task in the setup (numba types it by its
    NamedTuple; not cached, the type lives here) and equals the Python path."""
    monkeypatch.setattr(impedance_config, "NULLSPACE_TASKS", (TorsoTask, ElbowSpring))
    setup = ImpedanceLawSetup.from_config(arm_robot.model, _config())
    plant = arm_robot.float_plant
    x = np.array([0.1, -0.2, 0.3, 0.5, -0.6, 0.2, 0.1, -0.3, 0.4, 0.5])
    context, without_base = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    plant.SetPositionsAndVelocities(without_base, law.state_without_base_velocity(x, 5, 3))
    terms = law.plant_terms(plant, context, without_base, plant.GetFrameByName("tcp"))
    gains = numerics.Gains(np.array([200.0]), np.array([200.0]), np.array([2.0, 3.0]), M_ADM)
    pose = np.array([0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    arguments = (law.UNKNOWN_GRADIENT, terms, x, pose, gains, setup)
    compiled, _ = numba.njit(numerics.step_terms)(*arguments)
    python, _ = numerics.step_terms(*arguments)
    np.testing.assert_allclose(compiled.tau, python.tau, rtol=1e-13, atol=1e-13)
    without_toy = setup._replace(nullspace_tasks=(setup.nullspace_tasks[0], setup.avoidance))
    assert np.abs(python.tau - numerics.step_terms(*arguments[:-1], without_toy)[0].tau).max() > 0.1
    state = NullspaceState(x[:5], x[5:], 0.0, np.zeros(0))
    np.testing.assert_allclose(tasks_torque(setup.nullspace_tasks, state), [0, 0, 0, 0, 7.0 * 0.6],
                               rtol=1e-15)


def test_task_joints_must_be_upper_body_joints(arm_robot):
    with pytest.raises(ConfigError, match=r"^toy: 'base_planar' is not a controlled upper-body joint$"):
        upper_indices(arm_robot.model, ["base_planar"], "toy")


def test_a_task_torque_with_other_argument_names_is_refused():
    """The compiled dispatch passes (task, state, tau0) by these names."""
    with pytest.raises(TypeError, match=r"the arguments must be \(task, state, tau0\), not \('task', 's', 'tau0'\)"):
        nullspace_torque(ElbowSpring)(lambda task, s, tau0: tau0)
