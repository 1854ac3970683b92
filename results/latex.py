"""results.tex: the finished conditions as a LaTeX table (booktabs) to paste into a paper."""
from __future__ import annotations

import math
from typing import List

from results.table import DIFF_HEADS, diff_metrics, final_evals

SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
           "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
           "<": r"\textless{}", ">": r"\textgreater{}"}


def escape(text: str) -> str:
    return "".join(SPECIAL.get(c, c) for c in text)


def _num(v: float, signed: bool = False) -> str:
    """A number in math mode, so a minus is a minus; 'never' for inf, '--' for nan."""
    if math.isinf(v):
        return "never"
    if math.isnan(v):
        return "--"
    return f"${v:+.3f}$" if signed else f"${v:.3f}$"


def _with_ci(mean: float, lo: float, hi: float, signed: bool = False) -> str:
    return f"{_num(mean, signed)} [{_num(lo, signed)}, {_num(hi, signed)}]"


def latex(rows: List[dict], level: float, base: dict = None, at: int = None) -> str:
    finished = [r for r in rows if r["status"] == "finished"]
    diffs = [n for n, _ in diff_metrics([base])] if base is not None else []
    head = ["Condition", "Seeds", "Final success [95\\% CI]", "IQM", f"Episodes to {level:g}", "AUC"]
    head += [f"Success at final-stage {at}"] if at else []
    for name in diffs:
        head += [escape(DIFF_HEADS[name].format(at=at, final="final success")).replace("Δ", "$\\Delta$")
                 + " [95\\% CI]", "$p$"]
    lines = ["% compare.py's results.tex; needs \\usepackage{booktabs}",
             *[f"% left out: {escape(r['condition'])} ({r['status']}, {r['seeds']} seeds)"
               for r in rows if r["status"] != "finished"],
             "\\begin{table}[t]", "\\centering",
             "\\begin{tabular}{l" + "r" * (len(head) - 1) + "}", "\\toprule",
             " & ".join(head) + " \\\\", "\\midrule"]
    for r in finished:
        to_level = r[f"episodes_to_{level:g}_median"]
        cells = [escape(r["condition"]), str(r["seeds"]),
                 _with_ci(r["final_success_mean"], r["final_success_ci_low"], r["final_success_ci_high"]),
                 _num(r["final_success_iqm"]), "never" if math.isinf(to_level) else f"{to_level:.0f}",
                 _num(r["auc"])]
        cells += [_num(r[f"success_at_final_stage_{at}_mean"])] if at else []
        for name in diffs:
            if r is base:
                cells += ["baseline", ""]
            else:
                cells += [_with_ci(r[f"diff_{name}"], r[f"diff_{name}_ci_low"], r[f"diff_{name}_ci_high"], True),
                          f"${r[f'diff_{name}_p']:.3f}$"]
        lines.append(" & ".join(cells) + " \\\\")
    seeds = sorted({r["seeds"] for r in finished})
    last = final_evals(finished)
    each = f" (each run's mean over its last {last} evaluations)" if last > 1 else ""
    caption = (f"Final success on the final task{each}: mean over seeds ({', '.join(map(str, seeds)) or 'none'} per "
               f"condition) with a 95\\% bootstrap interval; IQM, interquartile mean; episodes to {level:g}, median "
               "total training episodes at the first evaluation reaching it; AUC, area under the evaluation "
               "success curve over its episodes.")
    if base is not None:
        caption += (f" Differences from {escape(base['condition'])}: 95\\% bootstrap interval over seeds and a "
                    "two-sided permutation test's $p$" + (", both paired by seed." if base.get("_paired") else "."))
    lines += ["\\bottomrule", "\\end{tabular}", f"\\caption{{{caption}}}", "\\end{table}"]
    return "\n".join(lines) + "\n"
