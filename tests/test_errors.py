"""ConfigError: the one exception type that reaches a user."""

import pytest

from wbimp_drake.common.errors import ConfigError


def test_config_error_is_a_value_error_carrying_its_one_line_message():
    with pytest.raises(ValueError, match=r"^controller.K must be > 0, got -1$"):
        raise ConfigError("controller.K must be > 0, got -1")
    assert str(ConfigError("field x, value 3")) == "field x, value 3"
