"""Named platform models: a platform kind with its settings, as ``--set`` overrides.

``hardware_like`` is the lag platform on which E1 without compensation is stable but
lightly damped, everything is stable with compensation, and E3's 5 cm pull without
compensation reaches the torso-pitch torque limit within about 1.5 s
(wbimp_drake/studies/reproduce/hardware_region.py asks it of E3's 1 cm touch, which
takes 4.1 s here: by that criterion the preset lies outside).
From the command line it is::

    wbimp run diagrams/justin_e3.yaml --set platform.kind=lag \\
        --set platform.lag.bandwidth=100 --set platform.lag.delay=0
"""

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.registry import registered_kinds

PLATFORM_PRESETS = {
    "hardware_like": ("platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0"),
}


def platform_overrides(name: str, field: str = "platform") -> list[str]:
    """The overrides that put a scenario on platform ``name``: a kind of the registry
    (its default settings) or a preset of PLATFORM_PRESETS; a ConfigError otherwise."""
    if name in PLATFORM_PRESETS:
        return list(PLATFORM_PRESETS[name])
    if name in registered_kinds():
        return [f"platform.kind={name}"]
    raise ConfigError(
        f"{field} must be one of {', '.join(registered_kinds())} (platform kinds) or "
        f"{', '.join(PLATFORM_PRESETS)} (presets), got {name!r}"
    )
