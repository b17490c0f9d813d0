"""The one exception type that reaches a user: bad input, said in one line."""


class ConfigError(ValueError):
    """Invalid user input: the message names the field and the offending value.

    The CLI prints the message alone (no traceback) and exits non-zero.
    """
