"""Hand-derived closed loop of the 3-DOF linear robot (Sect. 3.5, docs/architecture.md, section 5).

Point masses m1 = m2 = m3 = 1 kg on one axis, x = r + q1 + q2, so
M_qq = [[m2+m3, m3], [m3, m3]], M_qr = [m2+m3; m3], C_qr = 0, no gravity.
"""

import numpy as np

M_QQ = np.array([[2.0, 1.0], [1.0, 1.0]])
M_QR = np.array([2.0, 1.0])
D_QQ = np.diag([1.0, 1.0])
J_Q = np.array([1.0, 1.0])  # dx/dq


def paper_state_matrix(m_adm, d_adm, stiffness, compensation):
    """A of z' = A z for z = (r, q1, q2, rd, qd1, qd2) under rd = rd_des (Table 2).

    m rdd + d rd = -K x~;  M_qr rdd + M_qq qdd = -K J_q^T x~ - D qd + c M_qr rdd, with
    c = 1 with compensation, 0 without, or the number ``compensation`` (its inertia scale).
    """
    c = float(compensation)
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    # rdd = (-K (r + q1 + q2) - d rd) / m
    rdd = np.zeros(6)
    rdd[0:3] = -stiffness / m_adm
    rdd[3] = -d_adm / m_adm
    A[3] = rdd
    M_inv = np.linalg.inv(M_QQ)
    force = np.zeros((2, 6))
    force[:, 0:3] = -stiffness * J_Q[:, None]
    force[:, 4:6] = -D_QQ
    force -= (1.0 - c) * np.outer(M_QR, rdd)
    A[4:6] = M_inv @ force
    return A


def task_space_matrix(m_adm, d_adm, stiffness, compensation):
    """The same loop in (x~, rd, qd1, qd2): the null-space positions are gone, so its
    eigenvalues are exactly the poles that decide stability."""
    A6 = paper_state_matrix(m_adm, d_adm, stiffness, compensation)
    # Positions enter only through x~ = r + q1 + q2 (the first three columns agree).
    A = np.zeros((4, 4))
    A[0, 1:4] = 1.0
    A[1:4, 0] = A6[3:6, 0]
    A[1:4, 1:4] = A6[3:6, 3:6]
    return A


def max_real(m_adm, d_adm, stiffness, compensation):
    return np.linalg.eigvals(task_space_matrix(m_adm, d_adm, stiffness, compensation)).real.max()


def full_diagram_matrix(m_adm, d_adm, stiffness, compensation, kp, kd):
    """A of the whole Diagram: plant (r, q1, q2, rd, qd1, qd2), then (r_des, rd_des).

    The ideal platform makes rdd = a = rdd_des + kd (rd_des - rd) + kp (r_des - r);
    the controller measures the plant's r.
    """
    c = 1.0 if compensation else 0.0
    A = np.zeros((8, 8))
    A[0:3, 3:6] = np.eye(3)
    A[6, 7] = 1.0
    rdd_des = np.zeros(8)
    rdd_des[0:3] = -stiffness / m_adm
    rdd_des[7] = -d_adm / m_adm
    a = rdd_des.copy()
    a[3] -= kd
    a[7] += kd
    a[0] -= kp
    a[6] += kp
    A[3] = a
    A[7] = rdd_des
    force = np.zeros((2, 8))
    force[:, 0:3] = -stiffness * J_Q[:, None]
    force[:, 4:6] = -D_QQ
    force += c * np.outer(M_QR, rdd_des) - np.outer(M_QR, a)
    A[4:6] = np.linalg.inv(M_QQ) @ force
    return A


def lag_diagram_matrix(m_adm, d_adm, stiffness, compensation, bandwidth, delay=0.0):
    """A of the whole Diagram with the lag platform, ordered as ``full_diagram_matrix``
    and then, with a delay T > 0, the Pade state w.

    The base follows rdd = a = w_v (rd_cmd - rd) with w_v the bandwidth and rd_cmd =
    rd_des (no delay) or 2 w - rd_des with w' = (2/T) (rd_des - w); its position is
    not fed back, and the compensation still uses the admittance's rdd_des.
    """
    c = 1.0 if compensation else 0.0
    n = 9 if delay > 0 else 8
    A = np.zeros((n, n))
    A[0:3, 3:6] = np.eye(3)
    A[6, 7] = 1.0
    rdd_des = np.zeros(n)
    rdd_des[0:3] = -stiffness / m_adm
    rdd_des[7] = -d_adm / m_adm
    a = np.zeros(n)
    a[3] = -bandwidth
    if delay > 0:
        a[7] = -bandwidth
        a[8] = 2.0 * bandwidth
        A[8, 7], A[8, 8] = 2.0 / delay, -2.0 / delay
    else:
        a[7] = bandwidth
    A[3] = a
    A[7] = rdd_des
    force = np.zeros((2, n))
    force[:, 0:3] = -stiffness * J_Q[:, None]
    force[:, 4:6] = -D_QQ
    force += c * np.outer(M_QR, rdd_des) - np.outer(M_QR, a)
    A[4:6] = np.linalg.inv(M_QQ) @ force
    return A


def lag_task_space_matrix(m_adm, d_adm, stiffness, compensation, bandwidth, delay=0.0):
    """The lag loop in (x~, rd, qd1, qd2, rd_des[, w]): without the null-space
    positions and r_des, which nothing reads, its eigenvalues are the deciding poles."""
    A_full = lag_diagram_matrix(m_adm, d_adm, stiffness, compensation, bandwidth, delay)
    keep = [3, 4, 5, 7] + ([8] if delay > 0 else [])  # rd, qd1, qd2, rd_des[, w]
    n = len(keep) + 1
    A = np.zeros((n, n))
    A[0, 1:4] = 1.0
    A[1:, 0] = A_full[keep, 0]  # positions enter only through x~ = r + q1 + q2
    A[1:, 1:] = A_full[np.ix_(keep, keep)]
    return A


def lag_max_real(m_adm, d_adm, stiffness, compensation, bandwidth, delay=0.0):
    return np.linalg.eigvals(
        lag_task_space_matrix(m_adm, d_adm, stiffness, compensation, bandwidth, delay)
    ).real.max()
