"""How loud Drake is: its INFO lines (Meshcat's "listening for connections", say) are
for someone debugging, not for a user waiting on a result."""

import logging

QUIET = logging.WARNING
VERBOSE = logging.INFO


def set_drake_log_level(level: int) -> None:
    """Sets the level of pydrake's ``drake`` logger, which Drake's own messages go to."""
    logging.getLogger("drake").setLevel(level)


def drake_log_level(verbose: bool) -> int:
    """The level a command runs Drake at: INFO with ``--verbose``, else WARNING."""
    return VERBOSE if verbose else QUIET
