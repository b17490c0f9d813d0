"""The disturbance observer on the platform's velocity command (docs/observers.md)."""

import dataclasses

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import InputPortIndex as In
from pydrake.systems.framework import OutputPortIndex as Out
from pydrake.systems.primitives import Linearize

from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.loop.fast_simulation import build_fast_simulation, fast_path_unsupported
from wbimp_drake.loop.simulation import build_simulation, simulate
from wbimp_drake.platforms.disturbance_observer import (
    DisturbanceObserver,
    DisturbanceObserver_,
    DisturbanceObserverConfig,
    observer_law,
)
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import Scenario


def _scenario(kind="lag", bandwidth=5.0, observer=0.0, delay=0.0, base=None):
    base = base or Scenario()
    platform = dataclasses.replace(
        base.platform, kind=kind,
        lag=dataclasses.replace(base.platform.lag, bandwidth=bandwidth, delay=delay),
        observer=DisturbanceObserverConfig(bandwidth=observer))
    return dataclasses.replace(base, platform=platform)


def _poles(scenario):
    loop = build_closed_loop(scenario)
    return closed_loop_poles(loop, loop.create_context())


def test_ports_sizes_and_autodiff():
    observer = DisturbanceObserver(3, 5, 10, 40.0)
    sizes = {observer.get_input_port(i).get_name(): observer.get_input_port(i).size()
             for i in range(observer.num_input_ports())}
    assert sizes == {"state": 10, "rd_cmd": 3}
    assert observer.get_rd_des_output_port().size() == 3
    assert observer.get_disturbance_output_port().size() == 3
    assert isinstance(observer.ToAutoDiffXd(), DisturbanceObserver_[AutoDiffXd])


def test_law_against_hand_values():
    z_dot, u, d_hat = observer_law(np.array([1.0, -2.0]), np.array([0.5, 0.0]),
                                   np.array([0.25, 1.0]), 10.0)
    np.testing.assert_allclose(u, [0.75, -3.0], rtol=0, atol=1e-15)
    # z' = g (rd - u - z) = g (rd - rd_cmd)
    np.testing.assert_allclose(z_dot, [-5.0, 20.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(d_hat, [0.25, 1.0], rtol=0, atol=0)


def test_linearize_matches_the_analytic_jacobian():
    """x = z, inputs (state = (q, v), rd_cmd): z' = g (v_r - rd_cmd), u = rd_cmd - z."""
    g, nr, npos, nx = 7.0, 2, 3, 6
    observer = DisturbanceObserver(nr, npos, nx, g)
    context = observer.CreateDefaultContext()
    observer.get_state_input_port().FixValue(context, np.zeros(nx))
    observer.get_rd_cmd_input_port().FixValue(context, np.zeros(nr))
    by_state = Linearize(observer, context, input_port_index=In(0), output_port_index=Out(0))
    by_command = Linearize(observer, context, input_port_index=In(1), output_port_index=Out(0))
    estimate = Linearize(observer, context, input_port_index=In(1), output_port_index=Out(1))
    B_state = np.zeros((nr, nx))
    B_state[:, npos : npos + nr] = g * np.eye(nr)
    np.testing.assert_allclose(by_state.A(), np.zeros((nr, nr)), atol=1e-12)
    np.testing.assert_allclose(by_state.B(), B_state, atol=1e-12)
    np.testing.assert_allclose(by_state.D(), np.zeros((nr, nx)), atol=1e-12)
    np.testing.assert_allclose(by_command.B(), -g * np.eye(nr), atol=1e-12)
    np.testing.assert_allclose(by_command.C(), -np.eye(nr), atol=1e-12)
    np.testing.assert_allclose(by_command.D(), np.eye(nr), atol=1e-12)
    np.testing.assert_allclose(estimate.C(), np.eye(nr), atol=1e-12)
    np.testing.assert_allclose(estimate.D(), np.zeros((nr, nr)), atol=1e-12)


@pytest.mark.parametrize("field, value, match", [
    ("bandwidth", -1.0, r"platform.observer.bandwidth must be a finite number >= 0, got -1.0"),
    ("bandwidth", float("inf"), r"platform.observer.bandwidth must be a finite number >= 0"),
])
def test_bad_bandwidth(field, value, match):
    with pytest.raises(ConfigError, match=match):
        _scenario(observer=value).validate()


def test_refused_on_the_ideal_platform():
    with pytest.raises(ConfigError, match=r"platform.observer.bandwidth must be 0 on the ideal"):
        _scenario(kind="ideal", observer=10.0).validate()


def test_absent_observer_changes_nothing():
    """bandwidth 0: the lag loop and its poles are the lag platform's alone."""
    loop = build_closed_loop(_scenario(observer=0.0))
    assert not loop.diagram.HasSubsystemNamed("disturbance_observer")
    with_zero = _poles(_scenario(observer=0.0)).remaining
    assert with_zero.size == _poles(_scenario(kind="ideal")).remaining.size + 1


def test_poles_converge_to_the_ideal_platform():
    """3-DOF loop on a 5 rad/s lag: as g grows the slow poles approach the ideal
    platform's (its tracking poles apart), and the observer loop's own pair is
    s^2 + w s + g w = 0 (docs/observers.md)."""
    ideal = np.sort_complex(_poles(_scenario(kind="ideal")).remaining)
    errors = []
    for g in (1e2, 1e3, 1e4):
        remaining = _poles(_scenario(observer=g)).remaining
        fast = remaining[np.abs(remaining) > 10.0]
        np.testing.assert_allclose(np.sort_complex(fast), np.sort_complex(np.roots([1, 5.0, 5.0 * g])),
                                   rtol=1e-4)
        slow = np.sort_complex(remaining[np.abs(remaining) <= 10.0])
        assert slow.size == ideal.size
        errors.append(np.abs(slow - ideal).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-4
    assert errors[0] / errors[2] > 50  # about 1/g


def test_fast_builder_falls_back_and_the_drake_loop_has_the_observer():
    scenario = _scenario(observer=20.0)
    assert "platform.observer" in fast_path_unsupported(scenario)
    assert build_fast_simulation(scenario) is None
    diagram, systems, _, _ = build_simulation(scenario)
    assert diagram.HasSubsystemNamed("disturbance_observer")
    assert "disturbance_observer" in systems.platform.subsystems


def test_on_the_type12_platform():
    justin = load_scenario(shipped_scenario("justin.yaml"))
    scenario = _scenario(kind="type12", observer=10.0, base=justin)
    diagram, systems, _, _ = build_simulation(scenario)
    observer = systems.platform.subsystems["disturbance_observer"]
    assert systems.platform.rd_des is observer.get_rd_cmd_input_port()
    assert diagram.HasSubsystemNamed("disturbance_observer")
    assert "observer 10 rad/s" in scenario.platform.describe()


def test_delayed_push_runs_with_and_without_the_observer():
    """3-DOF push on a 5 rad/s lag behind a 0.2 s delay (4 s; push 0.5-1.5 s): a 2 rad/s
    observer lowers the peak base velocity error |rd - rd_des| during the push, and
    raises the RMS error over the whole run (its integral action rings on)."""
    base = load_scenario(shipped_scenario("linear3dof_push.yaml"))
    base = dataclasses.replace(base, simulation=dataclasses.replace(base.simulation, duration=4.0))
    peak, rms = {}, {}
    for g in (0.0, 2.0):
        log = simulate(_scenario(observer=g, delay=0.2, base=base))
        assert not log.diverged
        error = log.v[:, 0] - log.rd_des[:, 0]
        peak[g] = np.abs(error[log.time <= 1.5]).max()
        rms[g] = np.sqrt(np.mean(error * error))
    assert peak[0.0] > 1e-3
    assert peak[2.0] < 0.9 * peak[0.0]
    assert rms[2.0] > 1.3 * rms[0.0]


def test_pade_delay_margin_brackets_the_verdict_change():
    """3-DOF push scenario on a 5 rad/s lag: without the observer no delay up to 1.2 s
    destabilizes it; with it the margin is finite and falls as g rises, and the loop
    is stable just below the margin and unstable at it."""
    from wbimp_drake.studies.reproduce.observers import ObserverStudy, _unstable, pade_delay_margin

    study = ObserverStudy(delay_max=1.2, delay_step=0.2, bisection_steps=6)
    base = load_scenario(shipped_scenario("linear3dof_push.yaml"))
    assert pade_delay_margin(base, 5.0, 0.0, study) == float("inf")
    margins = [pade_delay_margin(base, 5.0, g, study) for g in (1.0, 5.0)]
    assert 0 < margins[1] < margins[0] < 1.2
    resolution = study.delay_step / 2**study.bisection_steps
    assert _unstable(base, 5.0, margins[1], 5.0)
    assert not _unstable(base, 5.0, margins[1] - resolution, 5.0)


@pytest.mark.parametrize("file_name, bandwidth, observer, delays", [
    ("linear3dof_push.yaml", 5.0, 5.0, (0.03, 0.1, 0.37, 1.1)),
    ("justin.yaml", 20.0, 2.0, (0.15,)),
])
def test_pade_verdicts_from_two_linearizations_equal_one_at_each_delay(file_name, bandwidth, observer, delays):
    """A at any delay from A at two: its poles as a linearization at that delay gives."""
    from wbimp_drake.studies.reproduce.observers import _lag_scenario, pade_delay_verdict

    base = load_scenario(shipped_scenario(file_name))
    report = pade_delay_verdict(base, bandwidth, observer)
    for delay in delays:
        loop = build_closed_loop(_lag_scenario(base, bandwidth, delay, observer))
        exact = closed_loop_poles(loop, loop.create_context())
        ours = report(delay)
        assert ours.verdict == exact.verdict
        np.testing.assert_allclose(ours.max_real, exact.max_real, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(np.sort_complex(ours.remaining), np.sort_complex(exact.remaining),
                                   rtol=1e-6, atol=1e-8)


def _result(delayed_share_with_observer, margin_with_observer):
    from types import SimpleNamespace

    from wbimp_drake.studies.reproduce.observers import BasePushRun, ObserverResult

    def run(travel):
        time = np.linspace(0.0, 1.0, 11)
        q = np.zeros((11, 3))
        q[:, 0] = travel * time
        log = SimpleNamespace(time=time, q=q)
        return BasePushRun(log=log, force=np.zeros((11, 3)), tau_ext_r=np.zeros((11, 3)))

    labels = ("lag_5", "lag_5_obs_2", "lag_20_delay_0.1", "lag_20_delay_0.2", "lag_20_delay_0.2_obs_1")
    shares = {label: (0.0, 0.5) for label in labels}
    shares["lag_20_delay_0.1_obs_2"] = (delayed_share_with_observer, 0.9)
    return ObserverResult(shares=shares, descriptions={}, margins={0.0: 0.2, 1.0: margin_with_observer},
                          runs={"without": run(0.0), "with": run(0.2)}, push_force=30.0, gain=20.0)


@pytest.mark.parametrize("share, margin, holds", [(0.2, 0.1, True), (0.0, 0.3, False)])
def test_the_sections_claims_follow_the_numbers(share, margin, holds):
    from wbimp_drake.studies.reproduce.observers import (
        ObserverStudy, _caption, observer_hurts_behind_a_delay, observer_recovers_no_delay_margin)

    result = _result(share, margin)
    assert observer_hurts_behind_a_delay(result).holds is holds
    assert observer_recovers_no_delay_margin(result).holds is holds
    caption = _caption(result, ObserverStudy())
    assert ("recovers none of the margin" in caption) is holds
    assert ("observer hurts" in caption) is holds
    assert "the base yields by 20 cm" in caption


def test_e2_on_the_delayed_platform_with_and_without_the_observer():
    """diagrams/justin_e2_observer{_none,}.yaml, 0.9 s (the hand moves the TCP from
    0.5 s): both runs stay bounded; the observer changes how the base follows."""
    runs = {}
    for name in ("justin_e2_observer_none.yaml", "justin_e2_observer.yaml"):
        scenario = load_scenario(shipped_scenario(name))
        scenario.simulation.duration = 0.9
        runs[name] = simulate(scenario)
        assert not runs[name].diverged
    without, with_observer = runs["justin_e2_observer_none.yaml"], runs["justin_e2_observer.yaml"]
    assert with_observer.time.size == without.time.size
    assert np.abs(with_observer.v[:, :3] - without.v[:, :3]).max() > 1e-3
    assert np.abs(with_observer.q[:, :2]).max() > 0.01  # the hand moved the base


def test_margins_refuse_the_observer():
    """The margins cut the loop at the platform's command, which the observer's loop encloses."""
    from wbimp_drake.analysis.margins import margin_scenario

    with pytest.raises(ConfigError, match=r"platform.observer.bandwidth is 2: margins break the loop"):
        margin_scenario(_scenario(observer=2.0))
