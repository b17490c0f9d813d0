"""Hand-derived closed loop of the 3-DOF linear robot pressing on a wall along its axis
(docs/contact.md): tests/linear3dof_analytic.py's loop with a spring-damper on the TCP.

The wall's normal is the robot's axis, so the TCP's penetration is delta = x - x_w
with x = r + q1 + q2, and in contact the wall pushes back with F = -(k_e delta + d_e xd).
"""

import numpy as np

from linear3dof_analytic import D_QQ, J_Q, M_QQ, M_QR

# State order of the Diagram: plant (r, q1, q2, rd, qd1, qd2), then (r_des, rd_des).
R, RD, R_DES, RD_DES = 0, 3, 6, 7


def contact_diagram_matrix(m_adm, d_adm, stiffness, compensation, kp, kd, *,
                           k_env, d_env, rest_state, k_base=0.0):
    """A of the whole Diagram with the wall, in contact, on the ideal platform.

    tau_virt = -K x~ (the base row of tau_imp); the admittance's tau_ext is
    F ("reaction"), -k_b r_des ("base_spring"), -tau_virt ("projection": the
    pressing direction is the base's only one) or 0 ("none");
    rdd_des = (tau_virt + tau_ext - d rd_des) / m. The ideal platform rejects the
    wall's force on the base, rdd = a = rdd_des + kd (rd_des - rd) + kp (r_des - r);
    the upper body: M_qq qdd + M_qr a = -K J_q x~ - D qd + c M_qr rdd_des + J_q F.
    """
    c = 1.0 if compensation else 0.0
    A = np.zeros((8, 8))
    A[0:3, 3:6] = np.eye(3)
    A[R_DES, RD_DES] = 1.0
    x_tilde = np.zeros(8)
    x_tilde[0:3] = 1.0
    xd = np.zeros(8)
    xd[3:6] = 1.0
    force = -k_env * x_tilde - d_env * xd
    tau_virt = -stiffness * x_tilde
    tau_ext = {"reaction": force, "projection": -tau_virt, "none": np.zeros(8),
               "base_spring": -k_base * np.eye(8)[R_DES]}[rest_state]
    rdd_des = (tau_virt + tau_ext) / m_adm
    rdd_des[RD_DES] -= d_adm / m_adm
    a = rdd_des.copy()
    a[RD] -= kd
    a[RD_DES] += kd
    a[R] -= kp
    a[R_DES] += kp
    A[RD] = a
    A[RD_DES] = rdd_des
    upper = np.outer(J_Q, tau_virt + force)
    upper[:, 4:6] -= D_QQ
    upper += c * np.outer(M_QR, rdd_des) - np.outer(M_QR, a)
    A[4:6] = np.linalg.inv(M_QQ) @ upper
    return A
