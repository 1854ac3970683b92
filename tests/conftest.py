import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# one torch thread in the test processes, as runs have (sim.torch_threads): two workers each with
# torch's default of a thread per core oversubscribe the cores (tests/test_agents.py, -n 2: 81 s
# with the default, 34 s with one)
torch.set_num_threads(1)


@pytest.fixture(autouse=True)
def _kernel_environment_kept():
    """A test that changes a variable steering numerical kernels (MKL_CBWR and the like) in this
    worker fails itself: the programs later tests start from the worker would inherit it and
    compute on other kernels, failing far from the cause (curriculum/kernels.py sets MKL_CBWR)."""
    from curriculum.provenance import KERNEL_ENV
    before = {k: os.environ.get(k) for k in KERNEL_ENV}
    yield
    changed = [k for k in KERNEL_ENV if os.environ.get(k) != before[k]]
    for k in changed:  # put back, so the tests after it run as they would have
        if before[k] is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = before[k]
    assert not changed, f"the test changed {', '.join(changed)} in the test process's environment"
