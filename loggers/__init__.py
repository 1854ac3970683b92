"""Views of a run beside its CSV files (the source of truth), found by name: `logger=csv`
(the CSV files only), `logger=tensorboard` (also TensorBoard event files), `logger=mlflow` (an MLflow
run), `logger=wandb` (a Weights & Biases run per sitting); more at once with `logger.views=[...]`."""
from loggers.base import LOGGERS, Logger, LoggerConfig, make_logger, register
from loggers import mlflow, tensorboard, wandb  # noqa: F401  (importing registers them)

__all__ = ["LOGGERS", "Logger", "LoggerConfig", "make_logger", "register"]
