"""Every committed comparison table reproduces from its published runs with today's statistics
(scipy.stats' bootstrap and permutation tests): the report's `compare.py ... --out docs/results/<x>`
commands run again into a scratch directory give the same results.csv, number for number."""
import csv
import math
import re
import subprocess
import sys

import pytest

from tests import forkserver
from tests.cli import ROOT

REPORT = ROOT / "docs" / "results" / "README.md"


def committed_comparisons():
    lines, out, i = REPORT.read_text().splitlines(), [], 0
    while i < len(lines):
        cmd = lines[i].strip()
        while cmd.endswith("\\"):
            i += 1
            cmd = cmd[:-1].rstrip() + " " + lines[i].strip()
        found = re.search(r"--out (docs/results/\S+)", cmd)
        if cmd.startswith("python compare.py docs/results/") and found and (ROOT / found.group(1) / "results.csv").exists():
            out.append((cmd.split("  #")[0].strip(), found.group(1)))
        i += 1
    return out


def same(a: str, b: str) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    return (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= 1e-9 * max(1.0, abs(x))


COMPARISONS = committed_comparisons()


def test_the_report_names_its_committed_tables():
    assert len(COMPARISONS) >= 10, COMPARISONS


@pytest.mark.parametrize("cmd,out", COMPARISONS, ids=[o for _, o in COMPARISONS])
def test_a_committed_table_reproduces_number_for_number(cmd, out, tmp_path):
    args = subprocess.run(["bash", "-c", f"printf '%s\\n' {cmd}"], cwd=ROOT, capture_output=True,
                          text=True).stdout.split("\n")  # the shell's globbing, as the report's reader gets
    args = [a for a in args if a][1:]
    k = args.index("--out")
    args[k + 1] = str(tmp_path / "cmp")
    res = forkserver.run([*args, "--no-plots"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    old = list(csv.DictReader(open(ROOT / out / "results.csv")))
    new = list(csv.DictReader(open(tmp_path / "cmp" / "results.csv")))
    assert [r["condition"] for r in new] == [r["condition"] for r in old]
    for a, b in zip(old, new):
        differ = {k: (a[k], b.get(k)) for k in a if k in b and not same(a[k], b[k])}
        assert not differ, (a["condition"], differ)
