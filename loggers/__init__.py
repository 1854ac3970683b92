"""Views of a run beside its CSV files (the source of truth), found by name: `logger=csv`
(the CSV files only) or `logger=tensorboard` (also TensorBoard event files)."""
from loggers.base import LOGGERS, Logger, LoggerConfig, make_logger, register
from loggers import tensorboard  # noqa: F401  (importing registers it)

__all__ = ["LOGGERS", "Logger", "LoggerConfig", "make_logger", "register"]
