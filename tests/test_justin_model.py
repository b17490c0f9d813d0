"""Tests of models/rollin_justin/rollin_justin.urdf, the Rollin' Justin model.

The model is loaded the way the library loads it: a Parser whose package map has
`wbimp_models` -> <repo>/models, into a continuous MultibodyPlant.
"""

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    JacobianWrtVariable,
    PlanarJoint,
    RevoluteJoint,
    WeldJoint,
)
from pydrake.solvers import Solve

from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants

REPO = Path(__file__).resolve().parents[1]
MODELS_DIR = REPO / "models"
JUSTIN_URL = "package://wbimp_models/rollin_justin/rollin_justin.urdf"
JUSTIN_FILE = MODELS_DIR / "rollin_justin" / "rollin_justin.urdf"
TCP_FRAME = "r_gripper_tool_frame"

TORSO_JOINTS = ["torso1_joint", "torso2_joint", "torso3_joint", "torso4_joint"]
RIGHT_ARM_JOINTS = [f"right_arm{i}_joint" for i in range(1, 8)]
WELDED_JOINTS = [f"left_arm{i}_joint" for i in range(1, 8)] + [
    "left_palm_joint", "right_palm_joint", "head1_joint", "head2_joint"]

BASE_MASS = 145.0
HAND_MASS = 1.40

# Nominal posture for the experiments (generalized positions; m and rad):
#   base (x, y, theta) = 0;
#   torso (yaw, pitch2, pitch3, pitch4) = (0, -0.3, 0.8, -0.5): lower torso link leaning
#     back 0.3 rad, upper link forward 0.5 rad, chest upright (q2 + q3 + q4 = 0);
#   right arm = (-0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0): elbow low beside the body and
#     bent 1.75 rad (100 deg), TCP 0.38 m in front of the right shoulder and 0.35 m below
#     it, the hand pointing forward and about 30 deg up.
# The welded left arm of the model is this arm posture mirrored.
NOMINAL_POSTURE = np.array([
    0.0, 0.0, 0.0,
    0.0, -0.3, 0.8, -0.5,
    -0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0,
])
# Where the nominal posture puts the TCP (world frame, m).
NOMINAL_TCP = np.array([0.527, -0.204, 1.245])


def load_justin(*, strict=True):
    """A finalized continuous plant holding only Justin, and Justin's model instance."""
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    if strict:
        parser.SetStrictParsing()   # every parser warning becomes an error
    parser.package_map().Add("wbimp_models", str(MODELS_DIR))
    (model,) = parser.AddModels(url=JUSTIN_URL)
    plant.Finalize()
    return plant, model


@pytest.fixture(scope="module")
def justin():
    plant, model = load_justin()
    return plant, model, plant.CreateDefaultContext()


@pytest.fixture
def nominal(justin):
    plant, model, context = justin
    plant.SetPositions(context, NOMINAL_POSTURE)
    plant.SetVelocities(context, np.zeros(plant.num_velocities()))
    return plant, model, context


def robot_bodies(plant, model):
    return [plant.get_body(i) for i in plant.GetBodyIndices(model)]


def tcp_jacobian(plant, context):
    W = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, plant.GetFrameByName(TCP_FRAME),
        np.zeros(3), W, W)


# --- parsing ------------------------------------------------------------------------
def test_parses_without_warnings():
    # Strict parsing turns warnings (invalid inertias among them) into errors.
    plant, _ = load_justin(strict=True)
    assert plant.is_finalized()
    assert plant.time_step() == 0.0


def test_strict_parsing_rejects_an_invalid_inertia():
    # The reference URDF's palm inertia fails the triangle inequality; strict parsing
    # (what test_parses_without_warnings relies on) must reject such an inertia.
    bad = """<robot name="bad"><link name="palm"><inertial><mass value="1.4"/>
      <inertia ixx="0.03466" ixy="-0.00484" ixz="-0.00177" iyy="0.01509" iyz="0.00174"
               izz="0.00856"/></inertial></link></robot>"""
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    parser.SetStrictParsing()
    with pytest.raises(RuntimeError, match="triangle inequality"):
        parser.AddModelsFromString(bad, "urdf")


def test_committed_urdf_is_what_the_generator_writes():
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "make_justin_urdf.py"), "--check"],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_model_has_no_actuators_and_no_meshes(justin):
    plant, _, _ = justin
    assert plant.num_actuators() == 0
    assert "mesh" not in JUSTIN_FILE.read_text()


def test_the_library_takes_justin_as_a_robot():
    # The scenario's RobotConfig for Justin: base r = (x, y, theta), 11 upper-body joints.
    plants = RobotPlants(RobotConfig(
        model=JUSTIN_URL, base_joints=["base_planar"], tcp_frame=TCP_FRAME,
        posture=NOMINAL_POSTURE.tolist()))
    assert (plants.model.num_base, plants.model.num_upper) == (3, 11)
    assert plants.autodiff_plant.num_positions() == 14    # scalar conversion works


# --- base ---------------------------------------------------------------------------
def test_base_is_the_first_joint_and_planar(justin):
    plant, _, _ = justin
    joint = plant.GetJointByName("base_planar")
    assert isinstance(joint, PlanarJoint)
    assert joint.position_start() == 0 and joint.velocity_start() == 0
    assert joint.parent_body().index() == plant.world_body().index()
    assert joint.child_body().name() == "base_footprint"
    # The joint frames are the world frame and the base_footprint frame themselves.
    for frame in (joint.frame_on_parent(), joint.frame_on_child()):
        np.testing.assert_allclose(
            frame.GetFixedPoseInBodyFrame().GetAsMatrix4(), np.eye(4), atol=1e-15)
    assert plant.GetPositionNames(add_model_instance_prefix=False)[:3] == [
        "base_planar_x", "base_planar_y", "base_planar_qz"]


def test_base_coordinates_are_world_pose_and_world_velocity(justin):
    plant, _, context = justin
    q = NOMINAL_POSTURE.copy()
    q[:3] = (1.0, -2.0, np.pi / 2)
    v = np.zeros(plant.num_velocities())
    v[:3] = (0.3, 0.4, 0.5)
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    base = plant.GetBodyByName("base_footprint")
    X_WB = plant.EvalBodyPoseInWorld(context, base)
    np.testing.assert_allclose(X_WB.translation(), [1.0, -2.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(
        X_WB.rotation().matrix(), RotationMatrix.MakeZRotation(np.pi / 2).matrix(),
        atol=1e-14)
    # Rates of x and y are world-frame velocities, not base-frame ones.
    V_WB = plant.EvalBodySpatialVelocityInWorld(context, base)
    np.testing.assert_allclose(V_WB.translational(), [0.3, 0.4, 0.0], atol=1e-14)
    np.testing.assert_allclose(V_WB.rotational(), [0.0, 0.0, 0.5], atol=1e-14)


# The reference's base_link offset from base_footprint. We keep its height and centre
# the torso over the wheels (see BASE_LINK_XYZ in scripts/make_justin_urdf.py).
REFERENCE_BASE_LINK = np.array([0.25525, 0.225, 0.1616])


def test_base_link_frame_is_centred_over_the_wheels(justin):
    plant, _, _ = justin
    frame = plant.GetFrameByName("base_link")
    assert frame.body().name() == "base_footprint"
    np.testing.assert_allclose(
        frame.GetFixedPoseInBodyFrame().translation(), [0.0, 0.0, REFERENCE_BASE_LINK[2]])


# --- joints -------------------------------------------------------------------------
def test_dimensions(justin):
    plant, _, _ = justin
    assert plant.num_positions() == 14
    assert plant.num_velocities() == 14


@pytest.mark.parametrize("index, name", list(enumerate(TORSO_JOINTS + RIGHT_ARM_JOINTS)))
def test_upper_body_joint_order_and_axis(justin, index, name):
    plant, _, _ = justin
    joint = plant.GetJointByName(name)
    assert isinstance(joint, RevoluteJoint)
    assert joint.position_start() == 3 + index
    assert joint.velocity_start() == 3 + index
    np.testing.assert_array_equal(joint.revolute_axis(), [0.0, 0.0, 1.0])


@pytest.mark.parametrize("seed", range(4))
def test_torso_axes_are_yaw_then_three_parallel_pitch_axes(justin, seed):
    plant, _, context = justin
    rng = np.random.default_rng(seed)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    q = NOMINAL_POSTURE.copy()
    q[3:] = rng.uniform(lower[3:], upper[3:])
    q[2] = rng.uniform(-np.pi, np.pi)
    plant.SetPositions(context, q)

    def world_axis(name):
        joint = plant.GetJointByName(name)
        R_WF = joint.frame_on_parent().CalcPoseInWorld(context).rotation()
        return R_WF.multiply(joint.revolute_axis())

    np.testing.assert_allclose(world_axis("torso1_joint"), [0, 0, 1], atol=1e-9)
    pitch = world_axis("torso2_joint")
    assert abs(pitch[2]) < 1e-9             # horizontal
    for name in ("torso3_joint", "torso4_joint"):
        np.testing.assert_allclose(world_axis(name), pitch, atol=1e-9)


def test_joint_limits(justin):
    plant, _, _ = justin
    for name in TORSO_JOINTS + RIGHT_ARM_JOINTS:
        joint = plant.GetJointByName(name)
        assert np.all(np.isfinite(joint.position_lower_limits()))
        assert joint.position_lower_limits()[0] < joint.position_upper_limits()[0]
        np.testing.assert_allclose(joint.velocity_upper_limits(), [0.85])
        np.testing.assert_allclose(joint.velocity_lower_limits(), [-0.85])
    torso4 = plant.GetJointByName("torso4_joint")
    np.testing.assert_allclose(
        [torso4.position_lower_limits()[0], torso4.position_upper_limits()[0]], [-1.57, 0.0])


def test_effort_limits_in_the_urdf():
    # Without actuators Drake keeps no effort limits, so read them from the file.
    joints = {j.get("name"): j for j in ET.parse(JUSTIN_FILE).getroot().iter("joint")}
    efforts = {name: float(joints[name].find("limit").get("effort"))
               for name in TORSO_JOINTS + RIGHT_ARM_JOINTS}
    assert efforts.pop("torso2_joint") == 230.0    # the paper's torso-pitch limit
    assert set(efforts.values()) == {150.0}


def test_left_arm_and_head_are_welded(justin):
    plant, _, _ = justin
    for name in WELDED_JOINTS:
        assert isinstance(plant.GetJointByName(name), WeldJoint), name


# --- inertia ------------------------------------------------------------------------
def test_masses(justin):
    plant, model, context = justin
    masses = {b.name(): b.default_mass() for b in robot_bodies(plant, model)}
    assert masses["base_footprint"] == BASE_MASS
    assert masses["right_palm"] == masses["left_palm"] == HAND_MASS
    upper_body = plant.CalcTotalMass(context) - BASE_MASS
    assert 45.0 <= upper_body <= 52.0
    np.testing.assert_allclose(upper_body, 50.7203, atol=1e-4)


def test_every_spatial_inertia_is_physically_valid(justin):
    plant, model, context = justin
    bodies = robot_bodies(plant, model)
    invalid = [b.name() for b in bodies
               if not b.default_spatial_inertia().IsPhysicallyValid()]
    assert invalid == []
    composite = plant.CalcSpatialInertia(
        context, plant.world_frame(), [b.index() for b in bodies])
    assert composite.IsPhysicallyValid()
    np.testing.assert_allclose(composite.get_mass(), BASE_MASS + 50.7203, atol=1e-4)


def test_no_body_is_massless(justin):
    # Placeholder and dummy links were dropped, not kept with zero mass.
    plant, model, _ = justin
    assert all(b.default_mass() > 0.2 for b in robot_bodies(plant, model))


# --- kinematics ---------------------------------------------------------------------
def test_tcp_frame(justin):
    plant, _, _ = justin
    frame = plant.GetFrameByName(TCP_FRAME)
    assert isinstance(frame, FixedOffsetFrame)
    assert frame.body().name() == "right_palm"
    X_PT = frame.GetFixedPoseInBodyFrame()
    np.testing.assert_allclose(X_PT.translation(), [0.0, 0.0, 0.13])
    np.testing.assert_allclose(X_PT.rotation().matrix(), np.eye(3))


@pytest.mark.parametrize("frame, p_W", [
    ("torso2", [0.25525, 0.225, 0.8555]),
    ("torso4", [0.25525, 0.225, 1.4555]),
    ("right_arm1", [0.34326, -0.031, 1.6455]),
    ("right_arm5", [0.34327, -0.71516, 2.04049]),
    (TCP_FRAME, [0.34327, -0.9153, 2.15604]),
    ("head2", [0.34326, 0.225, 1.6905]),
])
def test_zero_configuration_matches_the_reference_kinematics(justin, frame, p_W):
    # Positions of the reference URDF's frames at q = 0, relative to base_link (its
    # rounded angles such as 1.57079 are exact pi/2 here, hence the 1e-4 m tolerance).
    plant, _, context = justin
    plant.SetPositions(context, np.zeros(plant.num_positions()))
    p_WB = plant.GetFrameByName("base_link").CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(
        plant.GetFrameByName(frame).CalcPoseInWorld(context).translation() - p_WB,
        np.asarray(p_W) - REFERENCE_BASE_LINK, atol=1e-4)


def test_nominal_posture(nominal):
    plant, _, context = nominal
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all(NOMINAL_POSTURE[3:] > lower[3:] + 0.3)
    assert np.all(NOMINAL_POSTURE[3:] < upper[3:] - 0.3)
    p_WT = plant.GetFrameByName(TCP_FRAME).CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(p_WT, NOMINAL_TCP, atol=1e-3)
    p_WS = plant.GetFrameByName("right_arm1").CalcPoseInWorld(context).translation()
    assert p_WT[0] - p_WS[0] > 0.35     # in front of the shoulder
    chest = plant.GetFrameByName("torso4").CalcPoseInWorld(context).translation()
    assert abs(p_WT[2] - chest[2]) < 0.2


def test_welded_left_arm_mirrors_the_nominal_right_arm(nominal):
    # The left arm is welded at the nominal right-arm angles; the arms are mirror images
    # about the torso's sagittal plane (the x-y plane of torso4).
    plant, _, context = nominal
    torso4 = plant.GetFrameByName("torso4")
    for right, left in [("right_arm4", "left_arm4"), (TCP_FRAME, "l_gripper_tool_frame")]:
        p_right = plant.GetFrameByName(right).CalcPose(context, torso4).translation()
        p_left = plant.GetFrameByName(left).CalcPose(context, torso4).translation()
        np.testing.assert_allclose(p_left, p_right * [1, 1, -1], atol=1e-9)


def test_tcp_jacobian_has_full_row_rank_at_nominal(nominal):
    plant, _, context = nominal
    J = tcp_jacobian(plant, context)
    assert J.shape == (6, 14)
    assert np.linalg.matrix_rank(J) == 6
    # The arm alone is not singular either.
    sigma_arm = np.linalg.svd(J[:, 7:], compute_uv=False)
    assert sigma_arm.min() > 0.2


def test_mass_matrix_is_symmetric_positive_definite_at_nominal(nominal):
    plant, _, context = nominal
    M = plant.CalcMassMatrix(context)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    eigenvalues = np.linalg.eigvalsh(M)
    assert eigenvalues.min() > 1e-3
    # The base block carries the whole robot's mass.
    np.testing.assert_allclose(M[0, 0], BASE_MASS + 50.7203, atol=1e-4)


def test_e1_forward_trajectory_is_reachable_with_the_arm_alone(nominal):
    # Experiment E1 moves the TCP 0.3 m forward. From the nominal posture the arm can
    # follow the straight line at fixed orientation with base and torso held, staying
    # inside its joint limits and away from singularities.
    plant, _, context = nominal
    tcp = plant.GetFrameByName(TCP_FRAME)
    W = plant.world_frame()
    X_WT0 = tcp.CalcPoseInWorld(context)
    q = NOMINAL_POSTURE.copy()
    for dx in np.linspace(0.05, 0.3, 6):
        ik = InverseKinematics(plant, with_joint_limits=True)
        prog = ik.prog()
        prog.AddBoundingBoxConstraint(NOMINAL_POSTURE[:7], NOMINAL_POSTURE[:7], ik.q()[:7])
        target = X_WT0.translation() + [dx, 0.0, 0.0]
        ik.AddPositionConstraint(tcp, np.zeros(3), W, target, target)
        ik.AddOrientationConstraint(tcp, RotationMatrix(), W, X_WT0.rotation(), 0.0)
        prog.AddQuadraticErrorCost(np.eye(14), q, ik.q())
        result = Solve(prog, q)
        assert result.is_success(), f"no IK solution {dx:.2f} m forward"
        q_next = result.GetSolution(ik.q())
        assert np.max(np.abs(q_next - q)) < 0.5      # no branch jump between steps
        q = q_next
        plant.SetPositions(context, q)
        sigma_arm = np.linalg.svd(tcp_jacobian(plant, context)[:, 7:], compute_uv=False)
        assert sigma_arm.min() > 0.1
    np.testing.assert_allclose(
        tcp.CalcPoseInWorld(context).translation(), X_WT0.translation() + [0.3, 0, 0],
        atol=1e-5)


def test_the_reference_base_offset_would_hide_the_e3_instability(tmp_path):
    """Why the torso is centred (models/rollin_justin/README.md): with the reference's
    literal base_link offset, E3's critical admittance is stable even without
    compensation; centred, it is unstable as on the robot (ideal platform)."""
    import importlib.util

    from wbimp_drake.loop.closed_loop import build_closed_loop
    from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
    from wbimp_drake.analysis.stability import closed_loop_poles

    spec = importlib.util.spec_from_file_location(
        "make_justin_urdf", REPO / "scripts" / "make_justin_urdf.py"
    )
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    generator.BASE_LINK_XYZ = tuple(REFERENCE_BASE_LINK)
    generator.BASE_COM = tuple(REFERENCE_BASE_LINK + np.array(generator.BASE_COM_IN_BASE_LINK))
    literal = tmp_path / "justin_reference_offset.urdf"
    literal.write_text(generator.write_urdf())

    verdicts = {}
    for name, model in [("centred", None), ("literal", str(literal))]:
        scenario = load_scenario(shipped_scenario("justin_e3.yaml"))
        if model:
            scenario.robot.model = model
        loop = build_closed_loop(scenario)
        context = loop.create_context()
        loop.controller.set_compensation(loop.controller.GetMyMutableContextFromRoot(context), False)
        verdicts[name] = closed_loop_poles(loop, context)
    assert verdicts["centred"].verdict == "unstable"
    assert verdicts["literal"].verdict == "stable"
    assert verdicts["literal"].max_real < -0.2
