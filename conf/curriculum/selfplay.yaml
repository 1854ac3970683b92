# Self-play from the start: two defenders played by the away learner (opponent `learn`,
# curriculum/away.py; its settings under `opponent`) for the whole budget, 30000 episodes.
name: selfplay
reset_optimizer: false
stages:
  selfplay:
    env: {defenders: 2, opponents: learn}
    episodes: 30000
