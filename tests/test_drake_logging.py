"""wbimp_drake.common.drake_logging: Drake's INFO lines only when asked for."""

import logging

import pytest

from wbimp_drake.common.drake_logging import drake_log_level, set_drake_log_level


@pytest.fixture
def drake_logger():
    logger = logging.getLogger("drake")
    level = logger.level
    yield logger
    logger.setLevel(level)


def test_info_lines_show_only_when_verbose(drake_logger, caplog):
    for verbose, shown in ((False, False), (True, True)):
        caplog.clear()
        set_drake_log_level(drake_log_level(verbose))
        drake_logger.info("Meshcat listening for connections at http://localhost:7000")
        drake_logger.warning("a warning always shows")
        messages = [record.getMessage() for record in caplog.records]
        assert ("Meshcat listening for connections at http://localhost:7000" in messages) == shown
        assert "a warning always shows" in messages
