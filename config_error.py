"""The one error type for bad input: every package raises it, run.py turns it into one line and exit 2."""


class ConfigError(ValueError):
    """A bad config value: the message names the key, the value and what is allowed."""
