# @package _global_
# Self-play: the defenders are played by a second learner (curriculum/away.py), with the
# attackers' agent settings unless opponent.agent sets its own; zero-sum reward.
#   python run.py env=env4 opponent=learn
env:
  opponents: learn
