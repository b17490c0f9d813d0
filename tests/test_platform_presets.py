"""wbimp_drake.platforms.presets: platform names as ``--set`` overrides."""

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.presets import PLATFORM_PRESETS, platform_overrides
from wbimp_drake.platforms.registry import PLATFORM_KINDS
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario


def test_kinds_and_presets():
    assert platform_overrides("lag") == ["platform.kind=lag"]
    assert platform_overrides("hardware_like") == list(PLATFORM_PRESETS["hardware_like"])
    scenario = apply_overrides(Scenario(), platform_overrides("hardware_like"))
    assert scenario.platform.kind == "lag"
    assert (scenario.platform.lag.bandwidth, scenario.platform.lag.delay) == (100.0, 0.0)
    for kind in PLATFORM_KINDS:
        assert apply_overrides(Scenario(), platform_overrides(kind)).platform.kind == kind


def test_an_unknown_name_is_refused_with_the_choices():
    with pytest.raises(ConfigError, match=r"^--platform must be one of ideal, .* \(platform kinds\) or hardware_like \(presets\), got 'hover'$"):
        platform_overrides("hover", field="--platform")
