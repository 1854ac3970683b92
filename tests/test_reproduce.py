"""results.reproduce: a published study's seeds rerun here and compared with what was published."""
import pytest

from tests.cli import TINY_SINGLE, run

STUDY = ["-m", "+experiment=paper_env2", "agent=ppo", "reward=shaped,sparse", "seed=0,1", *TINY_SINGLE[1:],
         "sim.nthread=1"]


def test_a_tiny_study_reproduces_here_with_no_difference_and_continues(tmp_path):
    study = tmp_path / "study"
    res = run([*STUDY, f"hydra.sweep.dir={study}"])
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "again"
    args = ["results.reproduce", str(study), "--baseline", "reward=sparse", "--out", str(out)]
    res = run(args, script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "4 runs reproduced" in res.stdout
    table = [line for line in res.stdout.splitlines() if line.startswith("| reward=")]
    assert len(table) == 4 + 2  # 2 conditions x (final, auc), then shaped's 2 differences from sparse
    for line in table[:4]:  # same code and machine: the same runs, so no difference at all
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[1] == "2" and cells[3] == cells[4] and cells[5] == "+0.000" and cells[7] == "1.000", line
    for line in table[4:]:  # the verdict read off both: the same numbers
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[2:5] == cells[5:8], line
    assert (out / "reproduce.md").read_text() in res.stdout
    again = run(args, script="-m")  # continued: every rerun is finished, nothing runs again
    assert again.returncode == 0 and "rerunning" not in again.stderr and again.stdout == res.stdout


@pytest.mark.parametrize("args,needle", [(["{tmp}/nope"], "no such study directory"),
                                         (["{tmp}", "--seeds", "a,b"], "--seeds a,b: expected comma-separated")])
def test_bad_input_is_one_line(tmp_path, args, needle):
    res = run(["results.reproduce", *[a.format(tmp=tmp_path) for a in args]], script="-m")
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
