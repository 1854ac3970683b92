"""Adapters that expose stepwise's scenarios to other libraries (PettingZoo): scene and reward composed, so
they sit above both envs/ and rewards/."""
