# The run's CSV files only (metrics.csv, eval.csv, updates.csv are always written).
name: csv
steps_per_s_every: 100
