# TensorBoard event files in <run dir>/tensorboard/ beside the CSV files: tensorboard --logdir runs/
name: tensorboard
steps_per_s_every: 100   # episodes between perf/env_steps_per_s points
