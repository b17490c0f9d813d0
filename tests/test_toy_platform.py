"""A platform kind defined in this file, registered without editing the package.

The kind is a velocity-controlled base with feedforward, rdd = rdd_des + k (rd_des -
rd): its scalar-convertible system (for Linearize), its float-only law (for the
fast path) and its traits are all here, and one call registers it. It then runs
through Linearize, a sampled verdict, a delay margin and the fast simulation.
"""

import dataclasses

import numpy as np
import pytest
from numba.extending import register_jitable

from pydrake.systems.framework import BasicVector_

from wbimp_drake.analysis.broken_loop import BrokenLoop
from wbimp_drake.analysis.margins import crossing_delays, platform_cuts
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.analysis.stability import STABLE, closed_loop_poles
from wbimp_drake.common.validation import require_positive
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.platforms.base_force import (
    AccelerationPlatformShell,
    add_acceleration_platform,
    define_acceleration_platform,
)
from wbimp_drake.platforms.ports import PlatformKind, PlatformTraits
from wbimp_drake.platforms.prescribed_base import PrescribedLaw, prescribed_variant
from wbimp_drake.platforms import registry
from wbimp_drake.platforms.registry import kinds_with, register_platform_kind
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

GAIN = 15.0  # 1/s


@dataclasses.dataclass
class FirstOrderConfig:
    """The base velocity's gain k (1/s)."""

    gain: float = GAIN

    def describe(self):
        return f"{self.gain:g} 1/s"

    def validate(self, field="platform.first_order"):
        require_positive(self.gain, f"{field}.gain")


@register_jitable
def first_order_acceleration(rd, rd_des, rdd_des, gain):
    return rdd_des + gain * (rd_des - rd)


class _FirstOrderShell(AccelerationPlatformShell):
    """The base force that gives rdd = rdd_des + k (rd_des - rd), exactly."""

    def _build(self, T, robot_plants, config):
        self._build_shell(T, robot_plants)
        config.validate()
        self._config = config
        self._gain = self.DeclareNumericParameter(BasicVector_[T]([config.gain]))
        self._rd_des = self.DeclareVectorInputPort("rd_des", self._nr)
        self._rdd_des = self.DeclareVectorInputPort("rdd_des", self._nr)

    def _commanded_acceleration(self, context, r, rd):
        gain = context.get_numeric_parameter(self._gain).GetAtIndex(0)
        return first_order_acceleration(rd, self._rd_des.Eval(context), self._rdd_des.Eval(context), gain)


FirstOrderPlatform_ = define_acceleration_platform("FirstOrderPlatform_", _FirstOrderShell)


def _add(builder, *, config, robot_plants, plant):
    return add_acceleration_platform(builder, kind=KIND, system=FirstOrderPlatform_[None](robot_plants, config))


def _prescribed_acceleration(r, rd, references, w, gains):
    n = r.size
    return first_order_acceleration(rd, references[n:2 * n], references[2 * n:], gains[0]), w * 0.0


def _prescribed_law(config):
    return PrescribedLaw(_prescribed_acceleration, np.array([config.gain]), 0)


KIND = PlatformKind(
    name="first_order", config_type=FirstOrderConfig, add=_add,
    traits=PlatformTraits(linearizable=True, feeds_back_r_des=False),
    summary="rd follows rd_des with feedforward, at gain k", fast=prescribed_variant(_prescribed_law))


@pytest.fixture(scope="module")
def scenario():
    """The 3-DOF push on the toy kind, registered for this module's tests only (other
    tests list the registered kinds in their messages)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(registry, "_KINDS", dict(registry._KINDS))
        register_platform_kind(KIND)
        scenario = load_scenario(shipped_scenario("linear3dof_push.yaml"))
        scenario.platform.kind = "first_order"
        scenario.validate()
        yield scenario


def test_the_registry_takes_the_kind_and_its_traits(scenario):
    assert "first_order" in kinds_with("linearizable") and "first_order" in kinds_with("fast")
    assert "first_order" not in kinds_with("observable")
    assert scenario.platform.describe() == "first_order platform (15 1/s)"


def test_linearize_finds_the_base_velocity_error_pole(scenario):
    """rd - rd_des obeys e' = -k e exactly, so -k is a pole of the closed loop."""
    loop = build_closed_loop(scenario)
    assert loop.systems.platform.kind == "first_order"
    report = closed_loop_poles(loop, loop.create_context())
    assert report.verdict == STABLE
    assert np.abs(report.poles + GAIN).min() < 1e-6


def test_a_sampled_verdict_and_a_delay_margin(scenario):
    sweep = AdmittanceSweep(scenario)
    m_adm, d_adm = float(scenario.admittance.mass[0]), float(scenario.admittance.damping[0])
    rate = SampledSweep(sweep, scenario.simulation.control_period).rate_at(m_adm, d_adm, True)
    assert rate < 0
    broken = BrokenLoop(sweep, platform_cuts)
    margin = crossing_delays(*(x[None] for x in broken.linearize_at(m_adm, d_adm, True)))[0]
    assert 0 < margin


def test_the_fast_simulation_runs_as_the_drake_loop(scenario):
    scenario.simulation.duration = 1.2  # the push starts at 0.5 s
    fast, drake = simulate(scenario), simulate(scenario, fast=False)
    assert (fast.path, drake.path) == ("fast", "drake")
    assert np.abs(drake.push_force).max() > 0 and np.abs(drake.q - drake.q[0]).max() > 1e-4
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
