"""The arm's manipulability, which the singularity avoidance keeps above m_0
(control/nullspace.py: SingularityAvoidance), and its gradient.

m = sqrt(det(J_a J_a^T)) of the TCP Jacobian's arm columns, and dm/dq_arm by central
differences of the plant's TCP Jacobians at shifted positions (control/impedance_law.py:
``manipulability_gradient`` asks the plant for them). Jitable, as the law's numerics:
the gradient's differences run compiled for floats (``MANIPULABILITY_DIFFERENCES``).
"""

import numpy as np

from wbimp_drake.common.jit import FloatKernel, jitable
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.common.scalars import determinant, times_sparse

compiled_from(__file__)


@jitable
def manipulability(J: np.ndarray, arm: np.ndarray) -> float:
    """m = sqrt(det(J_a J_a^T)) of the TCP Jacobian's arm columns."""
    J_arm = J[:, arm]
    return determinant(J_arm @ J_arm.T) ** 0.5


@jitable
def manipulability_shortfall(J: np.ndarray, arm: np.ndarray, threshold: float) -> float:
    """m_0 - m: positive where the singularity avoidance acts."""
    return threshold - manipulability(J, arm)


@jitable
def manipulability_differences(jacobians: np.ndarray, S: np.ndarray, arm: np.ndarray, step: float
                               ) -> np.ndarray:
    """dm/dq_arm by central differences: ``jacobians[2 c]`` and ``jacobians[2 c + 1]``
    are the plant's TCP Jacobians with arm column c shifted by +step and -step; S maps
    y to the plant's coordinates."""
    gradient = np.zeros(jacobians.shape[0] // 2) * jacobians[0, 0, 0]
    for c in range(gradient.size):
        plus = manipulability(times_sparse(np.ascontiguousarray(jacobians[2 * c]), S), arm)
        minus = manipulability(times_sparse(np.ascontiguousarray(jacobians[2 * c + 1]), S), arm)
        gradient[c] = (plus - minus) / (2.0 * step)
    return gradient


MANIPULABILITY_DIFFERENCES = FloatKernel(manipulability_differences)
