"""wbimp_drake.platforms.ports: what a platform kind adds and reads."""

import pytest

from wbimp_drake.platforms.ports import LOOP_SIGNALS, PlatformPorts, PlatformTraits
from wbimp_drake.platforms.registry import PLATFORM_KINDS

TRAITS = PlatformTraits(linearizable=True, feeds_back_r_des=False)


def test_reads_and_the_named_inputs():
    ports = PlatformPorts(kind="k", traits=TRAITS, system=None, plant_state="x", f_r="f",
                          inputs={"r_des": "p1", "rdd_des": "p3"})
    assert ports.reads("r_des") and not ports.reads("rd_des") and not ports.reads("tau_q")
    assert (ports.r_des, ports.rdd_des) == ("p1", "p3")
    with pytest.raises(KeyError, match="rd_des"):
        ports.rd_des


def test_unknown_signals_are_refused():
    with pytest.raises(ValueError, match=r"^platform 'k' reads unknown loop signals \['q_des'\] \(known: r_des, rd_des"):
        PlatformPorts(kind="k", traits=TRAITS, system=None, plant_state=None, f_r=None,
                      inputs={"q_des": None})
    assert set(LOOP_SIGNALS) >= {"r_des", "tau_q"}
    assert "ideal" in PLATFORM_KINDS
