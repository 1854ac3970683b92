"""`learn`: the defenders are played by a second learner (the `opponent` config: its agent,
its reward), from their own observations (envs/layout.py, away_pieces). The backends take its
actions from run.py; this function is never called."""
from opponents.registry import opponent


@opponent("learn", "played by a second learner (opponent.agent), from the defenders' own observations",
          learned=True)
def learn(scene, k):
    raise RuntimeError("opponent 'learn' acts through the away learner, not a scripted policy")
