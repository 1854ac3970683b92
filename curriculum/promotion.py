"""Promotion criteria: when a stage ends.

Rules a stage can set (any combination):
  episodes      promote after this many episodes in the stage
  threshold     promote when the success rate over the last `window` episodes reaches
                it, once at least max(min_episodes, window) episodes were played
  max_episodes  promote anyway after this many
`combine: any` promotes on the first rule that holds; `combine: all` needs both
`episodes` and `threshold` (max_episodes still promotes anyway).
"""
from __future__ import annotations

from collections import deque
from typing import Optional


class Promotion:
    def __init__(self, stage):
        self.stage = stage
        self.window = deque(maxlen=stage.window)
        self.count = 0

    def success_rate(self) -> float:
        return sum(self.window) / len(self.window) if self.window else 0.0

    def add(self, success: bool) -> Optional[str]:
        """Count one finished episode; return the rule that promotes now, or None."""
        self.count += 1
        self.window.append(bool(success))
        s = self.stage
        length_ok = s.episodes is not None and self.count >= s.episodes
        threshold_ok = (s.threshold is not None
                        and self.count >= max(s.min_episodes, s.window)
                        and self.success_rate() >= s.threshold)
        if s.combine == "all" and s.episodes is not None and s.threshold is not None:
            if length_ok and threshold_ok:
                return "episodes+threshold"
        else:
            if threshold_ok:
                return "threshold"
            if length_ok:
                return "episodes"
        if s.max_episodes is not None and self.count >= s.max_episodes:
            return "max_episodes"
        return None

    def state_dict(self) -> dict:
        return {"window": list(self.window), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.window.extend(state["window"])
        self.count = state["count"]
