"""A small mobile manipulator with an independent, symbolic model (sympy).

A 10 kg base on a planar joint (x, y, theta), a yaw joint at (A, 0, H) on the base
and a pitch joint L1 further on, with point masses M1 (end of link 1) and M2 (end
of link 2, the TCP). Its base rotation couples into the arm through Coriolis and
centrifugal forces (C_qr != 0) and gravity acts on the pitch joint, so it checks
every term of eq. (17) against Lagrange's equations derived here by hand.
"""

import functools

import numpy as np
import sympy as sp

A, H, L1, L2 = 0.2, 0.3, 0.4, 0.35
M1, M2, BASE_MASS, BASE_INERTIA = 1.5, 0.8, 10.0, 1.0
GRAVITY = 9.81

URDF = f"""<?xml version="1.0"?>
<robot name="planar_arm">
  <link name="base">
    <inertial><mass value="{BASE_MASS}"/>
      <inertia ixx="{BASE_INERTIA}" ixy="0" ixz="0" iyy="{BASE_INERTIA}" iyz="0" izz="{BASE_INERTIA}"/>
    </inertial>
  </link>
  <joint name="base_planar" type="planar">
    <parent link="world"/><child link="base"/><axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="{L1} 0 0"/><mass value="{M1}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="{A} 0 {H}"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="{L2} 0 0"/><mass value="{M2}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="{L1} 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
  </joint>
  <frame name="tcp" link="link2" xyz="{L2} 0 0" rpy="0 0 0"/>
</robot>
"""


def write_urdf(directory):
    path = directory / "planar_arm.urdf"
    path.write_text(URDF)
    return str(path)


@functools.lru_cache(maxsize=None)
def _symbolic():
    y = sp.symbols("x y theta phi1 phi2")
    yd = sp.symbols("xd yd thetad phi1d phi2d")
    x, y_, th, p1, p2 = y
    heading = th + p1
    joint1 = sp.Matrix([x + A * sp.cos(th), y_ + A * sp.sin(th), H])
    mass1 = joint1 + L1 * sp.Matrix([sp.cos(heading), sp.sin(heading), 0])
    mass2 = mass1 + L2 * sp.Matrix(
        [sp.cos(heading) * sp.cos(p2), sp.sin(heading) * sp.cos(p2), -sp.sin(p2)]
    )

    def velocity(p):
        return p.jacobian(sp.Matrix(y)) * sp.Matrix(yd)

    kinetic = (
        BASE_MASS * (yd[0] ** 2 + yd[1] ** 2) / 2
        + BASE_INERTIA * yd[2] ** 2 / 2
        + M1 * (velocity(mass1).T * velocity(mass1))[0] / 2
        + M2 * (velocity(mass2).T * velocity(mass2))[0] / 2
    )
    potential = GRAVITY * (M1 * mass1[2] + M2 * mass2[2])
    M = sp.hessian(kinetic, yd)
    n = len(y)
    # Coriolis/centrifugal force from the Christoffel symbols of M.
    coriolis = sp.Matrix(
        [
            sum(
                sp.Rational(1, 2)
                * (sp.diff(M[i, j], y[k]) + sp.diff(M[i, k], y[j]) - sp.diff(M[j, k], y[i]))
                * yd[j]
                * yd[k]
                for j in range(n)
                for k in range(n)
            )
            for i in range(n)
        ]
    )
    gravity = sp.Matrix([sp.diff(potential, yi) for yi in y])
    args = (y, yd)
    return (
        sp.lambdify(args, M, "numpy"),
        sp.lambdify(args, coriolis, "numpy"),
        sp.lambdify(args, gravity, "numpy"),
        sp.lambdify(args, mass2, "numpy"),
    )


def mass_matrix(q, v):
    return np.array(_symbolic()[0](q, v), dtype=float)


def coriolis(q, v):
    return np.array(_symbolic()[1](q, v), dtype=float).ravel()


def gravity(q):
    return np.array(_symbolic()[2](q, np.zeros(5)), dtype=float).ravel()


def tcp_position(q):
    return np.array(_symbolic()[3](q, np.zeros(5)), dtype=float).ravel()


def accelerations(q, v, generalized_force, tcp_force=np.zeros(3)):
    """vdot from Lagrange's equations, with ``tcp_force`` (world frame) on the TCP."""
    step = 1e-7
    J_tcp = np.column_stack([
        (tcp_position(q + step * e) - tcp_position(q - step * e)) / (2 * step) for e in np.eye(5)
    ])
    h = coriolis(q, v) + gravity(q) - J_tcp.T @ tcp_force
    return np.linalg.solve(mass_matrix(q, v), generalized_force - h)


def tcp_push(robot_plants, force):
    """``force`` (world frame) on the TCP, as the list an external_forces port takes."""
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    push = ExternallyAppliedSpatialForce()
    push.body_index = robot_plants.float_plant.GetBodyByName("link2").index()
    push.p_BoBq_B = [L2, 0.0, 0.0]  # the TCP
    push.F_Bq_W = SpatialForce(np.zeros(3), force)
    return [push]
