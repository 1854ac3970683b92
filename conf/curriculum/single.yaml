# One stage on the chosen env as configured (Environments 1 and 2 of the paper).
name: single
reset_optimizer: false
stages:
  train:
    episodes: 10000
