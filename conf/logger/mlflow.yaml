# MLflow beside the CSV files: parameters from the config, the same rows as TensorBoard gets,
# the config and summary as artefacts. Default store: <run dir>/mlflow.db (SQLite); a server or a
# shared database with logger.tracking_uri=... (mlflow ui --backend-store-uri sqlite:///<run dir>/mlflow.db).
# With TensorBoard too: logger=mlflow logger.views=[tensorboard]
name: mlflow
steps_per_s_every: 100
tracking_uri: null
experiment: stepwise
