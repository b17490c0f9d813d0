"""Friction along the surface: a tangential spring and damper that stick up to Coulomb's
limit and slip beyond it (docs/contact.md, "Friction").

The spring pulls the TCP toward its anchor, the point of the surface where the contact
sticks. At rest in stick the contact is a spring k_t and a damper d_t along the
surface, so a loop at rest in contact linearizes with them. Past Coulomb's limit
mu F_n the force is clipped to it, and a slip (``slipped_anchor``, the simulated
loop's periodic update) drags the anchor after the TCP: sliding, the wiper feels
about mu F_n against its motion.
"""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd

from wbimp_drake.common.scalars import float_value


def tangential_part(normal: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """(I - n n^T) vector: the part of ``vector`` along the surface (n the unit normal)."""
    return vector - normal * (normal @ vector)


def tangential_force(p_WT: np.ndarray, v_WT: np.ndarray, normal: np.ndarray, pressing: float | AutoDiffXd,
                     coefficient: float | AutoDiffXd, stiffness: float | AutoDiffXd, damping: float | AutoDiffXd,
                     anchor: np.ndarray) -> np.ndarray:
    """F_t = -(k_t P (p_WT - anchor) + d_t P v_WT) with P = I - n n^T, clipped to
    |F_t| <= mu F_n (N, world frame).

    ``pressing`` F_n >= 0 (N) is the normal force's magnitude, ``coefficient`` mu,
    ``stiffness`` k_t (N/m), ``damping`` d_t (N s/m), ``anchor`` the stick point (m).
    Inside the limit F_t is linear in the state; the clip compares squares, so an
    AutoDiffXd at rest (F_t = 0) never meets the norm's derivative at zero.
    """
    raw = -(stiffness * tangential_part(normal, p_WT - anchor) + damping * tangential_part(normal, v_WT))
    squared = raw @ raw
    limit = coefficient * pressing
    if float_value(squared) <= float_value(limit * limit):
        return raw
    return raw * (limit / np.sqrt(squared))


def slipped_anchor(p_WT: np.ndarray, normal: np.ndarray, pressing: float, coefficient: float,
                   stiffness: float, anchor: np.ndarray) -> np.ndarray:
    """The anchor after a slip (m): moved toward the TCP along the surface just so far
    that the spring's force k_t |P (p_WT - anchor)| is at most mu F_n; unchanged in
    stick. Out of contact (F_n = 0) it moves to the TCP: the spring relaxes, and the
    next touch sticks where it lands."""
    stretch = tangential_part(normal, np.asarray(p_WT, dtype=float) - anchor)
    length = float(np.sqrt(stretch @ stretch))
    reach = coefficient * pressing / stiffness if stiffness > 0 else np.inf
    if length <= reach:
        return np.asarray(anchor, dtype=float)
    return anchor + stretch * (1.0 - reach / length)
