"""Writes models/rollin_justin/rollin_justin.urdf, wbimp-drake's Rollin' Justin model.

The model is generated once and committed; nothing generates it at run time. Edit the
tables below, re-run, and commit both files:

    python scripts/make_justin_urdf.py            # rewrite the committed URDF
    python scripts/make_justin_urdf.py --check    # exit 1 if the committed URDF is stale

Where the numbers come from (see models/rollin_justin/README.md): kinematics, limits,
masses and the link inertias of torso and arms are read off the public Rollin' Justin
URDF of cram2/pycram (resources/robots/rollin_justin.urdf, commit ca8d6bfc). That file
is GPL-3 and is not copied: its facts are re-typed here, its frame rotations (written
there as rounded roll-pitch-yaw angles) are restated as exact axis permutations or
elementary rotations, and its defects are repaired by the rules in INERTIA REPAIRS.
The torso-pitch torque limit of 230 Nm is from the paper (Dietrich et al. 2016, Sect. 5).
"""

import argparse
import math
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUTPUT = REPO / "models" / "rollin_justin" / "rollin_justin.urdf"

PI = math.pi


# ----------------------------------------------------------------------------------
# Rotations. R_PC: columns are the child frame's axes expressed in the parent frame.
# ----------------------------------------------------------------------------------
def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


_UNIT = {"x": 0, "y": 1, "z": 2}


def axes(x, y, z):
    """Rotation whose child x, y, z axes are the named parent axes: axes("+z", "+x", "+y")."""
    R = np.zeros((3, 3))
    for col, name in enumerate((x, y, z)):
        R[_UNIT[name[1]], col] = 1.0 if name[0] == "+" else -1.0
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0), (x, y, z)
    return R


IDENTITY = np.eye(3)


# ----------------------------------------------------------------------------------
# Inertias (about the centre of mass, in the link frame; URDF sign convention, i.e. the
# products are the matrix entries I_xy = -sum(m x y)).
# ----------------------------------------------------------------------------------
def box_inertia(mass, lx, ly, lz):
    """Solid box with edges lx, ly, lz along the link axes."""
    return (mass / 12 * (ly**2 + lz**2), mass / 12 * (lx**2 + lz**2),
            mass / 12 * (lx**2 + ly**2), 0.0, 0.0, 0.0)


def cylinder_z_inertia(mass, radius, length):
    """Solid cylinder whose axis is the link z axis."""
    i_perp = mass * (3 * radius**2 + length**2) / 12
    return (i_perp, i_perp, mass * radius**2 / 2, 0.0, 0.0, 0.0)


def sphere_inertia(mass, radius):
    i = 2 / 5 * mass * radius**2
    return (i, i, i, 0.0, 0.0, 0.0)


def rotate_inertia(inertia, R):
    """(ixx, iyy, izz, ixy, ixz, iyz) re-expressed in a frame rotated by R."""
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = R @ I @ R.T
    return (J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])


# ----------------------------------------------------------------------------------
# Model data
# ----------------------------------------------------------------------------------
@dataclass
class Visual:
    shape: str          # "box" (size), "cylinder" (radius, length; along z), "sphere" (radius)
    dims: tuple
    xyz: tuple = (0.0, 0.0, 0.0)
    R: np.ndarray = field(default_factory=lambda: IDENTITY)
    material: str = "justin_grey"


@dataclass
class Link:
    name: str
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)   # ixx iyy izz ixy ixz iyz
    visuals: list = field(default_factory=list)
    comment: str = ""


@dataclass
class Joint:
    name: str
    type: str            # "planar", "revolute", "fixed"
    parent: str
    child: str
    xyz: tuple = (0.0, 0.0, 0.0)
    R: np.ndarray = field(default_factory=lambda: IDENTITY)
    axis: tuple = (0.0, 0.0, 1.0)
    lower: float = None
    upper: float = None
    effort: float = None
    velocity: float = None
    comment: str = ""


# Turns a URDF cylinder (along z) to lie along the link y axis.
ALONG_Y = rot_x(PI / 2)

# --- base ---------------------------------------------------------------------------
BASE_MASS = 145.0
# base_link relative to base_footprint. The reference puts it at (0.25525, 0.225,
# 0.1616) from a footprint it calls the centre of the wheels; with a 0.45 m wide
# enclosure that would mount the torso on the enclosure's left edge, 0.34 m off the
# centre, which the robot does not have (its torso stands over the middle of the
# base). We keep the height and centre base_link over the wheels: the horizontal
# offset is taken to be the reference's corner convention, not a fact of the robot.
BASE_LINK_XYZ = (0.0, 0.0, 0.1616)
# Base centre of mass in base_link (reference value).
BASE_COM_IN_BASE_LINK = (-0.0002822, -0.0000164, 0.295663)
BASE_COM = tuple(a + b for a, b in zip(BASE_LINK_XYZ, BASE_COM_IN_BASE_LINK))
# INERTIA REPAIR (base): solid box about the reference centre of mass. Length = the
# wheel-axis distance 0.7895 m, width = the enclosure width 0.45 m, height 0.83 m = from
# the bottom of the wheel plate (0.04 m above the floor) to the torso flange (0.8555 m),
# which also centres the box on the reference centre of mass (0.457 m above the floor).
BASE_BOX = (0.7895, 0.45, 0.83)
WHEEL_RADIUS = 0.1016
WHEEL_X = 0.7895 / 2
# Lateral wheel position: not in the reference; the enclosure half-width (visual only).
WHEEL_Y = 0.225

TORSO1_XYZ_IN_BASE_LINK = (0.0, 0.0, 0.6939)

# --- limits -------------------------------------------------------------------------
VEL = 0.85            # rad/s, every joint of the reference
EFFORT = 150.0        # Nm, every torso and arm joint of the reference
TORSO_PITCH_EFFORT = 230.0   # Nm, the paper's torso-pitch limit (torso2_joint)
ARM_LOWER = (-2.96706, -2.0944, -2.96706, -2.0944, -2.96706, -0.785398, -0.785398)
ARM_UPPER = (2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 1.39626, 2.35619)

# --- right arm (DLR LWR III): joint frames in the parent link ------------------------
RIGHT_ARM_FRAMES = [
    # (xyz in parent, R_PJ)
    ((0.19, 0.088, -0.256), rot_y(5 * PI / 6)),   # on torso4: shoulder tilted 30 deg
    ((0.0, 0.0, 0.0), axes("+x", "+z", "-y")),
    ((0.0, 0.4, 0.0), axes("+z", "+x", "+y")),
    ((0.0, 0.0, 0.0), axes("+x", "+z", "-y")),
    ((0.0, 0.39, 0.0), axes("-x", "+z", "+y")),
    ((0.0, 0.0, 0.0), axes("+z", "-x", "-y")),
    ((0.0, 0.0, 0.0), axes("-z", "+x", "-y")),
]
LEFT_ARM_FRAMES = [
    ((0.19, 0.088, 0.256), rot_y(PI / 6) @ rot_x(PI)),
    ((0.0, 0.0, 0.0), axes("+x", "+z", "-y")),
    ((0.0, -0.4, 0.0), axes("+z", "+x", "+y")),
    ((0.0, 0.0, 0.0), axes("+x", "+z", "-y")),
    ((0.0, -0.39, 0.0), axes("+x", "-z", "+y")),
    ((0.0, 0.0, 0.0), axes("-z", "-x", "+y")),
    ((0.0, 0.0, 0.0), axes("+z", "+x", "+y")),
]
PALM_XYZ = (0.0, 0.1011, 0.0)          # in arm7, both arms
PALM_R = axes("-x", "+z", "+y")        # palm z along the hand, palm y across the fingers
TOOL_OFFSET = 0.13                     # TCP beyond the palm frame, along palm z

# Right-arm link inertial data (mass kg, com m, inertia kg m^2 about the com).
# The reference's right_arm7 inertia is a copy of right_arm6's; we use left_arm7's,
# mirrored like the rest of the arm (see LEFT_FROM_RIGHT below).
RIGHT_ARM_INERTIALS = [
    (2.6371, (0.0, 0.02029, -0.04594), (0.01711, 0.01682, 0.00452, 0.0, 0.0, -0.00165)),
    (2.3262, (0.0, 0.11406, 0.01645), (0.01997, 0.00447, 0.01921, 0.0, 0.0, 0.00359)),
    (2.2930, (0.0, 0.01801, -0.05394), (0.01692, 0.01644, 0.00424, 0.0, 0.0, -0.00163)),
    (2.2037, (0.0, 0.11374, 0.01367), (0.02052, 0.00451, 0.01972, 0.0, 0.0, 0.00372)),
    (0.7010, (0.0, 0.02190, -0.10562), (0.00541, 0.00505, 0.00210, 0.0, 0.0, -0.00140)),
    (1.6742, (0.0, -0.00726, -0.00579), (0.00324, 0.00308, 0.00297, 0.0, 0.0, 0.0)),
    (0.2700, (0.07194, 0.0, 0.02339), (0.00096, 0.00226, 0.00176, 0.0, -0.00083, 0.0)),
]
# The reference's left-arm links are its right-arm links turned by pi about the link x
# axis (com y, z negated; I_xy, I_xz negated).
LEFT_FROM_RIGHT = rot_x(PI)

HAND_MASS = 1.40
# Palm centre of mass in the palm frame (reference); the left hand mirrors y.
RIGHT_PALM_COM = (0.0015, -0.0115, 0.1066)
LEFT_PALM_COM = (0.0015, 0.0115, 0.1066)
# INERTIA REPAIR (palms): solid box of the hand's envelope, 0.06 m thick (palm x),
# 0.12 m across the fingers (palm y), 0.22 m long (palm z), about the reference com.
HAND_BOX = (0.06, 0.12, 0.22)

# --- torso -----------------------------------------------------------------------------
TORSO = [
    # name, joint xyz in parent, R_PJ, lower, upper, effort, mass, com, inertia
    ("torso1", None, IDENTITY, -1.74533, 3.31613, EFFORT, 4.5549,
     (-0.063841, 0.0127, -0.032823),
     (0.029416, 0.022660, 0.029708, 0.0013816, 0.0064371, -0.0019980)),
    ("torso2", (0.0, 0.0, 0.0), axes("+z", "+x", "+y"), -1.22173, 0.52360,
     TORSO_PITCH_EFFORT, 5.4704,
     (0.21859, -0.013020, 0.0062231),
     (0.034259, 0.094431, 0.072969, -0.0043096, -0.0019014, -0.0012349)),
    ("torso3", (0.3, 0.0, 0.0), IDENTITY, 0.174533, 2.33874, EFFORT, 2.9251,
     (0.15320, -0.022721, 0.0019283),
     (0.021025, 0.051822, 0.038951, -0.00015098, 0.000079910, -0.00065335)),
    ("torso4", (0.3, 0.0, 0.0), IDENTITY, -1.57, 0.0, EFFORT, 5.7595,
     (0.053666, 0.013429, -0.00068257),
     (0.039626, 0.041546, 0.025545, 0.0046321, -0.000078896, -0.0019776)),
]

# --- head (welded) ---------------------------------------------------------------------
HEAD1_XYZ = (0.235, 0.088, 0.0)        # on torso4
HEAD1_R = axes("+y", "+z", "+x")
HEAD2_R = axes("+x", "-z", "+y")
HEAD_LIMITS = ((-0.785398, 0.785398), (-0.436332, 0.785398))
# INERTIA REPAIR (head): the reference gives 2 kg and 3 kg with 1 kg m^2 placeholders
# and the centres of mass on the joint axes. We keep masses and centres of mass; the
# pan link is a solid cylinder (r 0.05 m, 0.1 m long, along its axis), the head a
# solid sphere (r 0.11 m).
HEAD1_MASS, HEAD2_MASS = 2.0, 3.0
HEAD1_CYL = (0.05, 0.10)
HEAD2_SPHERE = 0.11

# Nominal pose of the welded joints (rad). Left arm: the mirror image of the right arm's
# nominal posture (in the reference, equal joint angles give mirror-image arms about
# the torso's sagittal plane), so the left hand is in front of the left shoulder; head:
# both joints at zero.
RIGHT_ARM_NOMINAL = (-0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0)
LEFT_ARM_WELD = RIGHT_ARM_NOMINAL
HEAD_WELD = (0.0, 0.0)


# ----------------------------------------------------------------------------------
# Building the model
# ----------------------------------------------------------------------------------
def weld_comment(q, lower, upper):
    return f"Welded at {q:g} rad (revolute in the robot, limits {lower:g} .. {upper:g})."


def build():
    links, joints = [], []

    # Base: one body on the planar joint, origin on the floor at the wheel centre.
    base_visuals = [Visual("box", BASE_BOX, BASE_COM, material="justin_blue")]
    for sx in (1, -1):
        for sy in (1, -1):
            base_visuals.append(Visual(
                "cylinder", (WHEEL_RADIUS, 0.06),
                (sx * WHEEL_X, sy * WHEEL_Y, WHEEL_RADIUS), ALONG_Y, "justin_dark"))
    links.append(Link(
        "base_footprint", BASE_MASS, BASE_COM, box_inertia(BASE_MASS, *BASE_BOX),
        base_visuals,
        "Mobile base, 145 kg. Origin on the floor at the centre of the four wheels; "
        "the base_link frame below is the reference's base_link."))
    joints.append(Joint(
        "base_planar", "planar", "world", "base_footprint", axis=(0.0, 0.0, 1.0),
        comment="x, y, theta of base_footprint in the world; axis = plane normal."))

    # Torso.
    parent = "base_footprint"
    torso_xyz0 = tuple(a + b for a, b in zip(BASE_LINK_XYZ, TORSO1_XYZ_IN_BASE_LINK))
    torso_visuals = {
        "torso1": [Visual("cylinder", (0.11, 0.12), (-0.03, 0.0, -0.06))],
        "torso2": [Visual("cylinder", (0.08, 0.22), material="justin_dark"),
                   Visual("box", (0.30, 0.13, 0.18), (0.15, 0.0, 0.0))],
        "torso3": [Visual("cylinder", (0.075, 0.2), material="justin_dark"),
                   Visual("box", (0.30, 0.11, 0.16), (0.15, 0.0, 0.0))],
        "torso4": [Visual("cylinder", (0.075, 0.2), material="justin_dark"),
                   Visual("box", (0.26, 0.20, 0.38), (0.13, 0.03, 0.0))],
    }
    torso_comments = {
        "torso1": "Torso yaw.",
        "torso2": "First torso pitch joint (the paper's Fig. 8; 230 Nm limit).",
        "torso3": "Second torso pitch joint.",
        "torso4": "Passive torso pitch joint. In the robot it is mechanically coupled to "
                  "the active torso joints; here it is an ordinary revolute joint and "
                  "the coupling is realized by the controller code. Its effort is the "
                  "reference's value.",
    }
    for name, xyz, R, lo, hi, effort, mass, com, inertia in TORSO:
        joints.append(Joint(
            f"{name}_joint", "revolute", parent, name,
            torso_xyz0 if xyz is None else xyz, R, (0.0, 0.0, 1.0),
            lo, hi, effort, VEL, torso_comments[name]))
        links.append(Link(name, mass, com, inertia, torso_visuals[name]))
        parent = name

    # Arms: the right one articulated, the left one welded at LEFT_ARM_WELD.
    arm_visuals = [
        [Visual("cylinder", (0.065, 0.16), (0.0, 0.0, -0.06))],
        [Visual("sphere", (0.07,)),
         Visual("cylinder", (0.06, 0.30), (0.0, 0.2, 0.0), ALONG_Y)],
        [Visual("cylinder", (0.06, 0.14), (0.0, 0.0, -0.06))],
        [Visual("sphere", (0.065,)),
         Visual("cylinder", (0.055, 0.29), (0.0, 0.195, 0.0), ALONG_Y)],
        [Visual("cylinder", (0.05, 0.16), (0.0, 0.0, -0.09))],
        [Visual("sphere", (0.055,), material="justin_dark")],
        [Visual("cylinder", (0.045, 0.10), (0.0, 0.05, 0.0), ALONG_Y)],
    ]
    for side, frames, q_weld in (("right", RIGHT_ARM_FRAMES, None),
                                 ("left", LEFT_ARM_FRAMES, LEFT_ARM_WELD)):
        parent = "torso4"
        for i, ((xyz, R), (mass, com, inertia), lo, hi, vis) in enumerate(zip(
                frames, RIGHT_ARM_INERTIALS, ARM_LOWER, ARM_UPPER, arm_visuals)):
            name = f"{side}_arm{i + 1}"
            if side == "left":
                com = tuple(LEFT_FROM_RIGHT @ np.array(com))
                inertia = rotate_inertia(inertia, LEFT_FROM_RIGHT)
                vis = [Visual(v.shape, v.dims, tuple(LEFT_FROM_RIGHT @ np.array(v.xyz)),
                              LEFT_FROM_RIGHT @ v.R, v.material) for v in vis]
            if q_weld is None:
                joints.append(Joint(f"{name}_joint", "revolute", parent, name, xyz, R,
                                    (0.0, 0.0, 1.0), lo, hi, EFFORT, VEL))
            else:
                joints.append(Joint(
                    f"{name}_joint", "fixed", parent, name, xyz, R @ rot_z(q_weld[i]),
                    comment=weld_comment(q_weld[i], lo, hi)))
            links.append(Link(name, mass, com, inertia, vis))
            parent = name
        palm_com = RIGHT_PALM_COM if side == "right" else LEFT_PALM_COM
        joints.append(Joint(f"{side}_palm_joint", "fixed", parent, f"{side}_palm",
                            PALM_XYZ, PALM_R))
        links.append(Link(
            f"{side}_palm", HAND_MASS, palm_com, box_inertia(HAND_MASS, *HAND_BOX),
            [Visual("box", (0.05, 0.11, 0.12), (0.0, palm_com[1], 0.06), material="hand"),
             Visual("box", (0.03, 0.10, 0.12), (0.01, palm_com[1], 0.17), material="hand")],
            "Whole hand (palm and the four fingers, not modelled), 1.40 kg."))

    # Head, welded.
    joints.append(Joint("head1_joint", "fixed", "torso4", "head1", HEAD1_XYZ,
                        HEAD1_R @ rot_z(HEAD_WELD[0]),
                        comment=weld_comment(HEAD_WELD[0], *HEAD_LIMITS[0])))
    links.append(Link("head1", HEAD1_MASS, (0.0, 0.0, 0.0),
                      cylinder_z_inertia(HEAD1_MASS, *HEAD1_CYL),
                      [Visual("cylinder", HEAD1_CYL, material="justin_dark")]))
    joints.append(Joint("head2_joint", "fixed", "head1", "head2", (0.0, 0.0, 0.0),
                        HEAD2_R @ rot_z(HEAD_WELD[1]),
                        comment=weld_comment(HEAD_WELD[1], *HEAD_LIMITS[1])))
    links.append(Link("head2", HEAD2_MASS, (0.0, 0.0, 0.0),
                      sphere_inertia(HEAD2_MASS, HEAD2_SPHERE),
                      [Visual("sphere", (HEAD2_SPHERE,), material="justin_blue")]))

    frames = [
        ("base_link", "base_footprint", BASE_LINK_XYZ, IDENTITY),
        ("r_gripper_tool_frame", "right_palm", (0.0, 0.0, TOOL_OFFSET), IDENTITY),
        ("l_gripper_tool_frame", "left_palm", (0.0, 0.0, TOOL_OFFSET), IDENTITY),
    ]
    return links, joints, frames


# ----------------------------------------------------------------------------------
# Writing URDF
# ----------------------------------------------------------------------------------
def num(v):
    v = float(v)
    if abs(v) < 1e-12:
        return "0"
    return f"{v:.10g}"


def vec(v):
    return " ".join(num(a) for a in v)


def rpy(R):
    """URDF roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll); yaw = 0 at pitch = +-pi/2."""
    cos_pitch = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cos_pitch)
    if cos_pitch < 1e-9:
        roll, yaw = math.atan2(-R[1, 2], R[1, 1]), 0.0
    else:
        roll, yaw = math.atan2(R[2, 1], R[2, 2]), math.atan2(R[1, 0], R[0, 0])
    assert np.allclose(rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), R, atol=1e-12), R
    return (roll, pitch, yaw)


def origin(xyz, R):
    return f'<origin xyz="{vec(xyz)}" rpy="{vec(rpy(R))}"/>'


MATERIALS = {
    "justin_grey": "0.72 0.74 0.77 1",
    "justin_blue": "0.20 0.33 0.55 1",
    "justin_dark": "0.25 0.25 0.28 1",
    "hand": "0.35 0.35 0.38 1",
}

HEADER = """\
<?xml version="1.0"?>
<!-- Rollin' Justin (DLR) for wbimp-drake: the chain of Dietrich et al. (2016), Sect. 5.
     GENERATED by scripts/make_justin_urdf.py: edit the generator, not this file.

     Chain: base_planar (x, y, theta; generalized coordinates 0..2), torso1..torso4
     (3..6), right_arm1..right_arm7 (7..13). Left arm and head are welded in a nominal
     pose (fixed joints, masses kept). Fingers are not modelled: each palm carries the
     whole hand. No actuators, no collision geometry: the controller applies generalized
     forces. torso4_joint is the passive, mechanically coupled torso joint; it is an
     ordinary revolute joint here and the coupling is realized by the controller code.

     Numbers: joint origins, axes, limits, masses and the torso and arm inertias are the
     facts of the public Rollin' Justin URDF (cram2/pycram, resources/robots/
     rollin_justin.urdf, GPL-3, not copied), with frame rotations restated exactly
     (1.57079 -> pi/2). Effort limits are the reference's 150 Nm, except torso2_joint:
     230 Nm, the torso-pitch limit reported in the paper.

     INERTIA REPAIRS (rule: where the reference inertia is not physically valid or is a
     placeholder, use a solid primitive of the link's rough size about the reference's
     centre of mass, with the reference's mass):
     - base_footprint, 145 kg: the reference base_link inertia fails the triangle
       inequality. Solid box 0.7895 x 0.45 x 0.83 m (wheel-axis distance x enclosure
       width x wheel plate to torso flange) about the reference centre of mass.
     - right_palm, left_palm, 1.40 kg: the reference palm inertia fails the triangle
       inequality. Solid box 0.06 x 0.12 x 0.22 m (thickness x width x length of the
       hand) about the reference centre of mass.
     - head1 (2 kg) and head2 (3 kg) carry placeholder inertias (1 kg m^2): solid
       cylinder r 0.05 m x 0.1 m and solid sphere r 0.11 m.
     - finger links (0.03-0.05 kg with 0.1 kg m^2 placeholders) and the tool-frame dummy
       links (0.1 kg) are dropped; the tool frames are massless <frame> elements.
     - right_arm7: the reference repeats right_arm6's inertia; we use left_arm7's,
       mirrored like the rest of the arm.
-->
"""


def comment(text, indent):
    pad = " " * indent
    lines = textwrap.wrap(text, 84 - indent)
    if len(lines) == 1:
        return [f"{pad}<!-- {lines[0]} -->"]
    return ([f"{pad}<!-- {lines[0]}"] + [f"{pad}     {line}" for line in lines[1:]]
            + [f"{pad}-->"])


def write_urdf():
    links, joints, frames = build()
    out = [HEADER, '<robot name="rollin_justin">']
    for name, rgba in MATERIALS.items():
        out.append(f'  <material name="{name}"><color rgba="{rgba}"/></material>')
    out.append("")
    for link in links:
        if link.comment:
            out += comment(link.comment, 2)
        out.append(f'  <link name="{link.name}">')
        ixx, iyy, izz, ixy, ixz, iyz = link.inertia
        out.append("    <inertial>")
        out.append(f'      <origin xyz="{vec(link.com)}" rpy="0 0 0"/>')
        out.append(f'      <mass value="{num(link.mass)}"/>')
        out.append(f'      <inertia ixx="{num(ixx)}" ixy="{num(ixy)}" ixz="{num(ixz)}" '
                   f'iyy="{num(iyy)}" iyz="{num(iyz)}" izz="{num(izz)}"/>')
        out.append("    </inertial>")
        for v in link.visuals:
            if v.shape == "box":
                geom = f'<box size="{vec(v.dims)}"/>'
            elif v.shape == "cylinder":
                geom = f'<cylinder radius="{num(v.dims[0])}" length="{num(v.dims[1])}"/>'
            else:
                geom = f'<sphere radius="{num(v.dims[0])}"/>'
            out.append("    <visual>")
            out.append(f"      {origin(v.xyz, v.R)}")
            out.append(f"      <geometry>{geom}</geometry>")
            out.append(f'      <material name="{v.material}"/>')
            out.append("    </visual>")
        out.append("  </link>")
    out.append("")
    for j in joints:
        if j.comment:
            out += comment(j.comment, 2)
        out.append(f'  <joint name="{j.name}" type="{j.type}">')
        out.append(f'    <parent link="{j.parent}"/>')
        out.append(f'    <child link="{j.child}"/>')
        if j.type != "planar":
            out.append(f"    {origin(j.xyz, j.R)}")
        if j.type in ("revolute", "planar"):
            out.append(f'    <axis xyz="{vec(j.axis)}"/>')
        if j.type == "revolute":
            out.append(f'    <limit lower="{num(j.lower)}" upper="{num(j.upper)}" '
                       f'effort="{num(j.effort)}" velocity="{num(j.velocity)}"/>')
        out.append("  </joint>")
    out.append("")
    out += comment("Frames (Drake FixedOffsetFrame). r_gripper_tool_frame is the right "
                   "TCP, 0.13 m beyond the palm frame along the hand.", 2)
    for name, link, xyz, R in frames:
        out.append(f'  <frame name="{name}" link="{link}" xyz="{vec(xyz)}" '
                   f'rpy="{vec(rpy(R))}"/>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--check", action="store_true",
                        help="compare with the existing file instead of writing it")
    args = parser.parse_args(argv)
    text = write_urdf()
    if args.check:
        if not args.output.exists() or args.output.read_text() != text:
            print(f"{args.output} is out of date: run scripts/make_justin_urdf.py")
            return 1
        print(f"{args.output} is up to date")
        return 0
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
