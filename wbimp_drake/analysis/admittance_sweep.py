"""The closed loop re-parameterized per (m_adm, d_adm) grid point, and its linearization
there: affine in d_adm, and in (1/m_adm, d_adm/m_adm) when the controller does not
itself use M_adm (analysis/polemap.py maps it; the broken loops and the sampled-data
verdicts linearize beside it)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from tqdm import tqdm

from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.framework import Context, Diagram

from wbimp_drake.analysis.stability import linearize, make_pole_filter
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.impedance_law import autodiff_law_in_effect
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.scenario.schema import Scenario

# The affine model must reproduce a fresh Linearize to this relative accuracy.
AFFINE_TOLERANCE = 1e-9


class Linearizer:
    """Drake's Linearize of a Diagram's continuous state, many times, with the
    AutoDiffXd Diagram converted once: each call is what Linearize does after its
    conversion (time, state and parameters copied into the AutoDiffXd context, the
    state seeded with the identity, A the gradient of the time derivatives), so A is
    Linearize's, to the bit (tests/test_polemap.py), without rebuilding every system
    and plant of the loop per call."""

    def __init__(self, diagram: Diagram):
        self.diagram = diagram
        self.autodiff = diagram.ToAutoDiffXd()
        self.context = self.autodiff.CreateDefaultContext()

    def A(self, context: Context, tolerance: float = 1e-6) -> np.ndarray:
        """A at ``context``; a ConfigError where |x'| exceeds ``tolerance`` (as linearize's)."""
        self.context.SetTimeStateAndParametersFrom(context)
        self.autodiff.FixInputPortsFrom(self.diagram, context, self.context)
        x = context.get_continuous_state_vector().CopyToVector()
        self.context.SetContinuousState(InitializeAutoDiff(x).ravel())
        derivatives = self.autodiff.EvalTimeDerivatives(self.context).CopyToVector()
        if not np.all(np.abs(ExtractValue(derivatives)) <= tolerance):
            raise ConfigError("the closed loop is not at an equilibrium at robot.posture "
                              "(is the TCP target reachable and gravity compensated?)")
        gradient = ExtractGradient(derivatives)  # no columns where nothing depends on x
        return gradient if gradient.shape[1] == x.size else np.zeros((x.size, x.size))


class AdmittanceSweep:
    """One closed loop and one context, re-parameterized per grid point.

    For a base with several axes, the grid value sets the first axis; the others
    keep the scenario's ratios (Table 3's translation-to-rotation ratio for Justin).
    """

    def __init__(self, scenario: Scenario, start: np.ndarray | None = None):
        self.scenario = scenario
        self.loop = build_closed_loop(scenario)
        self.context = self.loop.create_context(start)  # settled from start's plant positions
        self.tolerance = 1e-6
        mass = np.asarray(scenario.admittance.mass, dtype=float)
        damping = np.asarray(scenario.admittance.damping, dtype=float)
        self.mass_ratio = mass / mass[0]
        self.damping_ratio = damping / damping[0] if damping[0] > 0 else np.ones_like(mass)
        self._admittance_context = self.loop.admittance.GetMyMutableContextFromRoot(self.context)
        self._controller_context = self.loop.controller.GetMyMutableContextFromRoot(self.context)
        # The object-array law is the reference path: Drake's Linearize per call, as before.
        self._linearizer = (None if autodiff_law_in_effect() == "object_arrays"
                            else Linearizer(self.loop.diagram))
        self.pole_filter = make_pole_filter(self.loop, self.context, self.linearize())

    def set_point(self, m_adm: float, d_adm: float, compensation: bool) -> None:
        """Sets the admittance (first axis; the others keep their ratios) and compensation."""
        self.loop.admittance.set_mass(self._admittance_context, m_adm * self.mass_ratio)
        self.loop.admittance.set_damping(self._admittance_context, d_adm * self.damping_ratio)
        self.loop.controller.set_compensation(self._controller_context, compensation)

    def linearize(self) -> np.ndarray:
        """A of the loop at the sweep's context as it is set."""
        if self._linearizer is None:
            return linearize(self.loop, self.context, self.tolerance)
        return self._linearizer.A(self.context, self.tolerance)

    def linearize_at(self, m_adm: float, d_adm: float, compensation: bool) -> np.ndarray:
        self.set_point(m_adm, d_adm, compensation)
        return self.linearize()

    def affine_model(self, compensation: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A0, P, Q) with A(m, d) = A0 + P / m + Q d / m, checked at a fourth point.

        Holds when the controller does not use the admittance inertia (constant
        damping, no null-space tasks); see ``row_models`` otherwise.
        """
        A11 = self.linearize_at(1.0, 1.0, compensation)  # 1/m = 1, d/m = 1
        A21 = self.linearize_at(0.5, 0.5, compensation)  # 1/m = 2, d/m = 1
        A12 = self.linearize_at(1.0, 2.0, compensation)  # 1/m = 1, d/m = 2
        P, Q = A21 - A11, A12 - A11
        A0 = A11 - P - Q
        m_check, d_check = 0.37, 2.9
        _check_model(A0 + P / m_check + Q * d_check / m_check,
                     self.linearize_at(m_check, d_check, compensation), "(1/m_adm, d_adm/m_adm)")
        return A0, P, Q

    def row_models(self, m_values: Sequence[float], compensation: bool, progress: tqdm | None = None,
                   d_range: tuple[float, float] = (1.0, 2.0), exact: dict | None = None
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
        """For each m: (B0, B1) with A(m, d) = B0 + d B1, as reduced matrices.

        A is always affine in d_adm: D_adm enters only rdd_des = (tau - D_adm rd)/M_adm
        of the admittance, and everything downstream takes rdd_des linearly with
        coefficients free of M_adm. So B1 = -(dxdot/drdd_des) M_adm^-1 (d D_adm/d d)
        scales as 1/m: two Linearize calls at the first m (at the ends of
        ``d_range``, so the grid interpolates) give it for every m. When the
        controller also models the base with M_adm (Mbar of eq. (20) in the damping
        design or the null-space projection), B0 needs one more call per m;
        otherwise three calls cover every m. Both models are checked against a
        fresh Linearize. ``exact``: a dict that receives each A linearized here by
        its (m, d), for a caller that would linearize there again.
        """
        reduce = self.pole_filter.reduce
        if not self.loop.controller.uses_admittance_inertia():
            A0, P, Q = self.affine_model(compensation)
            R0, RP, RQ = reduce(A0), reduce(P), reduce(Q)
            return [(R0 + RP / m, RQ / m) for m in m_values]
        d1, d2 = float(min(d_range)), float(max(d_range))
        if d2 <= d1:
            d2 = d1 + 1.0
        m_values = np.asarray(m_values, dtype=float)
        m_ref = m_values[0]
        exact = {} if exact is None else exact
        A_ref = exact[m_ref, d1] = self.linearize_at(m_ref, d1, compensation)
        exact[m_ref, d2] = self.linearize_at(m_ref, d2, compensation)
        slope_ref = (exact[m_ref, d2] - A_ref) / (d2 - d1)
        d_check = 0.5 * (d1 + d2) + 0.1 * (d2 - d1)
        rows = []
        for k, m in enumerate(m_values):
            A1 = A_ref if k == 0 else self.linearize_at(m, d1, compensation)
            exact[m, d1] = A1
            slope = slope_ref * (m_ref / m)
            if k in (0, m_values.size - 1):
                _check_model(A1 + (d_check - d1) * slope,
                             self.linearize_at(m, d_check, compensation), "d_adm")
            rows.append((reduce(A1 - d1 * slope), reduce(slope)))
            if progress is not None:
                progress.set_postfix_str(f"linearized {k + 1}/{m_values.size} rows")
        return rows


def _check_model(model, A, what):
    error = np.abs(model - A).max() / max(1.0, np.abs(A).max())
    if error > AFFINE_TOLERANCE:
        raise RuntimeError(
            f"the closed loop is not affine in {what} here (relative error {error:.2e}); "
            "use --exact"
        )
