import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# one torch thread in the test processes, as runs have (sim.torch_threads): two workers each with
# torch's default of a thread per core oversubscribe the cores (tests/test_agents.py, -n 2: 81 s
# with the default, 34 s with one)
torch.set_num_threads(1)
