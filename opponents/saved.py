"""`saved`: the defenders are a finished self-play run's defenders, frozen: the away learner's last
weights from the run directory in `opponent.saved`, acting from the defenders' own observations
(envs/layout.py, away_pieces) with sampled actions, never learning. A stage against them sits
between scripted defenders and `learn` (conf/curriculum/to_selfplay.yaml's kind of curriculum).
The backends take its actions from run.py; this function is never called."""
from opponents.registry import opponent


@opponent("saved", "a finished self-play run's defenders (opponent.saved), frozen, from their own observations",
          learned=True)
def saved(scene, k):
    raise RuntimeError("opponent 'saved' acts through run.py's saved defenders, not a scripted policy")
