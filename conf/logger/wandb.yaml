# Weights & Biases beside the CSV files: one W&B run per sitting (a resume starts the next),
# all of a run's sittings in one group, every tag against its own counter (episode, update).
# Offline by default: files in <run dir>/wandb/, uploaded later with
#   wandb sync <run dir>/wandb/offline-run-*
# logger.mode=online logs live (needs `wandb login` or WANDB_API_KEY). With TensorBoard too:
# logger=wandb logger.views=[tensorboard]
name: wandb
steps_per_s_every: 100
experiment: stepwise   # the W&B project
mode: offline          # offline | online
entity: null           # the team or user; null: the logged-in user's default
