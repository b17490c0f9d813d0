"""The rest-state comparison on the 3-DOF robot pressing on a wall (docs/contact.md)."""

from types import SimpleNamespace

import numpy as np
import pytest

from wbimp_drake import Scenario
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.studies.contact_study import compare_rest_states, contact_summary, rest_state_table

K_BASE = 2.0


@pytest.fixture(scope="module")
def rows():
    scenario = Scenario()  # K = 1 N/m, m_adm = d_adm = 1
    scenario.environment.surface = SurfaceConfig(point=[0.9, 0.0, 0.0], normal=[1.0, 0.0, 0.0],
                                                 stiffness=100.0, damping=1.0)
    scenario.environment.base_stiffness = [K_BASE]
    return {row.rest_state: row for row in compare_rest_states(scenario.validate(), drift_time=10.0)}


def test_the_paper_admittance_drifts_at_tau_virt_over_d_adm(rows):
    none = rows["none"]
    assert not none.at_rest
    # The TCP presses about 0.1 N (K times its 0.1 m depth): the base keeps moving.
    assert none.drift == pytest.approx(0.0985, rel=0.01)
    assert none.drift == pytest.approx(none.predicted_drift, rel=1e-2)  # still settling at 10 s


def test_the_candidates_come_to_rest_pressing(rows):
    # At rest K (x_des - x) = k delta: 1 * (0.1 - delta) = 100 delta.
    for name in ("reaction", "base_spring", "projection"):
        row = rows[name]
        assert row.at_rest and row.force == pytest.approx(0.1 / 1.01, rel=1e-6)
        assert max(row.max_real.values()) < 0
    # The posture spring holds the base F / K_b from its posture, toward the wall.
    assert rows["base_spring"].base_offset == pytest.approx(rows["base_spring"].force / K_BASE, rel=1e-6)
    assert rows["base_spring"].structural == 1 and rows["reaction"].structural == 2


def test_the_table_has_a_row_per_candidate(rows):
    table = rest_state_table(list(rows.values()))
    assert table.count("\n") == 5 and "| none | no |" in table and "| reaction | yes |" in table


def test_contact_summary_by_hand():
    scenario = Scenario()
    scenario.environment.surface = SurfaceConfig(point=[0.9, 0.0, 0.0], stiffness=100.0)
    scenario.environment.force_band = [9.0, 11.0]
    time = np.arange(0.0, 1.0, 0.1)  # 10 samples of 0.1 s (the last one counts 0 s)
    force = np.zeros((10, 3))
    force[2:, 0] = [10.0, 10.0, 12.0, 0.0, 0.0, 10.0, 10.0, 10.0]  # touches at 0.2 s, lost 0.5-0.7 s
    summary = contact_summary(scenario, SimpleNamespace(time=time, push_force=force))
    assert summary["contact_loss_time"] == pytest.approx(0.2)
    assert summary["contact_force_min"] == 0.0 and summary["contact_force_max"] == 12.0
    # 0.7 s after the first contact: 10 N for 0.2 + 0.2 s, 12 N for 0.1 s, 0 for 0.2 s.
    assert summary["force_in_band_share"] == pytest.approx(0.4 / 0.7)
    assert summary["contact_force_mean"] == pytest.approx((10.0 * 0.4 + 12.0 * 0.1) / 0.7)
    assert contact_summary(Scenario(), SimpleNamespace(time=time, push_force=force)) == {}
    # Along a wall with normal x: the pressing offset (x) is not a tracking error.
    tcp = np.zeros((10, 3))
    tcp[:, 0], tcp[-1, 1] = 0.01, 0.003
    log = SimpleNamespace(time=time, push_force=force, tcp_des=np.zeros((10, 7)))
    along = contact_summary(scenario, log, SimpleNamespace(tcp_position=tcp, tcp_error=None))
    assert along["tcp_error_along_surface_max"] == pytest.approx(0.003)
    assert along["tcp_error_along_surface_final"] == pytest.approx(0.003)
