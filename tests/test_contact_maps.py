"""Contact stability maps on the 3-DOF robot: each value against the hand derivation
(tests/linear3dof_contact.py), the sampled verdict that differs from the continuous
one, and kicked runs whose growth or decay the maps predict."""

import numpy as np
import pytest

from linear3dof_contact import contact_diagram_matrix
from wbimp_drake import Scenario
from wbimp_drake.analysis.contact_maps import ContactMaps, compute_contact_maps, contact_run, save_contact_maps
from wbimp_drake.output.contact_plots import plot_contact_maps
from wbimp_drake.environment.config import SurfaceConfig

D_ENV = 1.0


def wall(stiffness=100.0, m_adm=0.1, d_adm=0.1, compensation=True):
    """The 3-DOF robot (K = 1 N/m) pressing 0.1 m deep on a wall, its reaction fed back."""
    scenario = Scenario()
    scenario.admittance.mass, scenario.admittance.damping = [m_adm], [d_adm]
    scenario.impedance.compensation = compensation
    scenario.environment.surface = SurfaceConfig(point=[0.9, 0.0, 0.0], normal=[1.0, 0.0, 0.0],
                                                 stiffness=stiffness, damping=D_ENV)
    return scenario.validate()


def hand_max_real(k_env, m_adm, d_adm, compensation):
    """The deciding poles by hand: all but the two structural zeros and the ideal
    platform's tracking poles -10 and -40."""
    poles = list(np.linalg.eigvals(contact_diagram_matrix(
        m_adm, d_adm, 1.0, compensation, 400.0, 50.0, k_env=k_env, d_env=D_ENV, rest_state="reaction")))
    for split in (-10.0, -40.0, 0.0, 0.0):
        poles.pop(int(np.argmin(np.abs(np.array(poles) - split))))
    return max(p.real for p in poles)


def test_continuous_maps_match_the_hand_derivation():
    stiffness, m_values, d_values = [1.0, 1000.0], [0.02, 2.0], [0.05, 3.0]
    maps = compute_contact_maps(wall(), stiffness, m_values, d_values)
    for compensation in (True, False):
        for i, k in enumerate(stiffness):
            for j, m in enumerate(m_values):
                assert maps.maps[("m_adm", compensation, False)][i, j] == pytest.approx(
                    hand_max_real(k, m, 0.1, compensation), abs=1e-7)
            for j, d in enumerate(d_values):
                assert maps.maps[("d_adm", compensation, False)][i, j] == pytest.approx(
                    hand_max_real(k, 0.1, d, compensation), abs=1e-7)


def test_a_stiff_wall_through_a_light_admittance_is_unstable_only_sampled():
    """With the reaction fed back, the compensation reads rdd_des = (tau_virt + F) / m_adm:
    a stiff wall over a light admittance is a high gain that 1 kHz sampling destabilizes."""
    maps = compute_contact_maps(wall(), [1e4], [0.01, 10.0], [0.1], period=1e-3)
    assert maps.maps[("m_adm", True, False)][0, 0] < 0  # continuous: stable
    assert maps.maps[("m_adm", True, True)][0, 0] > 100  # sampled: unstable
    assert maps.maps[("m_adm", True, True)][0, 1] < 0  # a heavier admittance tolerates it
    np.testing.assert_array_equal(maps.tolerated_stiffness("m_adm", True, True), [np.nan, 1e4])


def test_sampled_growth_matches_the_map():
    run = contact_run(wall(1e4, 0.01), period=1e-3, duration=0.2, window=0.005, log_period=5e-4)
    assert run.predicted > 100
    assert run.decay.growth_rate == pytest.approx(run.predicted, rel=0.15)


@pytest.mark.parametrize("stiffness, m_adm, compensation", [(100.0, 0.01, False), (10.0, 1.0, True)])
def test_continuous_runs_match_the_map(stiffness, m_adm, compensation):
    run = contact_run(wall(stiffness, m_adm, compensation=compensation), duration=5.0)
    assert run.decay.growth_rate == pytest.approx(run.predicted, abs=0.1 + 0.2 * abs(run.predicted))
    assert np.sign(run.decay.growth_rate) == np.sign(run.predicted)


def test_the_maps_are_written_and_summarized(tmp_path):
    values = np.array([[-1.0, 2.0], [-0.5, -0.1], [3.0, -2.0]])  # 3 stiffnesses x 2 values
    maps = ContactMaps(stiffness=np.array([1.0, 10.0, 100.0]), m_adm=np.array([0.1, 1.0]),
                       d_adm=np.array([0.1, 1.0]), period=1e-3,
                       maps={(axis, c, s): values for axis in ("m_adm", "d_adm")
                             for c in (False, True) for s in (False, True)})
    np.testing.assert_array_equal(maps.tolerated_stiffness("m_adm", True, False), [10.0, np.nan])
    npz, png = save_contact_maps(maps, tmp_path / "maps")
    with np.load(npz) as saved:
        np.testing.assert_array_equal(saved["max_real_d_adm_nocomp_sampled"], values)
    assert png.stat().st_size > 10_000
    plot_contact_maps(maps.stiffness, {"m_adm": maps.m_adm, "d_adm": maps.d_adm}, maps.maps,
                      str(tmp_path / "again.png"), title="t")
    assert "unstable 33.3 %; stiffness tolerated at m_adm 0.1: 10 N/m, m_adm 1: nan N/m" in maps.summary()[0]
