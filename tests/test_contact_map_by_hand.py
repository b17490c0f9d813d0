"""The 3-DOF contact map to 1e-9 of the hand derivation (the issue's bound): every
value of both maps, with and without compensation, and the table top's with friction."""

import numpy as np

from linear3dof_contact import contact_diagram_matrix
from test_contact_maps import hand_max_real, wall
from test_friction import D_T, K_T, table_scenario
from wbimp_drake.analysis.contact_maps import compute_contact_maps


def test_every_map_value_is_the_hand_derivations_to_1e_9():
    stiffness, m_values, d_values = [1.0, 1000.0], [0.02, 2.0], [0.05, 3.0]
    maps = compute_contact_maps(wall(), stiffness, m_values, d_values)
    for compensation in (True, False):
        expected_m = [[hand_max_real(k, m, 0.1, compensation) for m in m_values] for k in stiffness]
        expected_d = [[hand_max_real(k, 0.1, d, compensation) for d in d_values] for k in stiffness]
        np.testing.assert_allclose(maps.maps[("m_adm", compensation, False)], expected_m, rtol=0, atol=1e-9)
        np.testing.assert_allclose(maps.maps[("d_adm", compensation, False)], expected_d, rtol=0, atol=1e-9)


def test_the_map_with_friction_is_the_hand_derivations():
    """On the table top the stick spring-damper (k_t, d_t) acts along the robot's axis:
    the map's value is the wall's by hand with (k_e, d_e) = (k_t, d_t), at every normal
    stiffness (the normal force does not move the robot; it sets the cone only)."""
    m_values = [0.05, 3.0]
    scenario = table_scenario()
    maps = compute_contact_maps(scenario, [50.0, 500.0], m_values, [1.0])
    for j, m in enumerate(m_values):
        poles = list(np.linalg.eigvals(contact_diagram_matrix(
            m, 1.0, 1.0, True, 400.0, 50.0, k_env=K_T, d_env=D_T, rest_state="reaction")))
        for split in (-10.0, -40.0, 0.0, 0.0):
            poles.pop(int(np.argmin(np.abs(np.array(poles) - split))))
        np.testing.assert_allclose(maps.maps[("m_adm", True, False)][:, j], max(p.real for p in poles),
                                   rtol=0, atol=1e-9)
