#!/usr/bin/env python3
"""Writes the shipped model's section of docs/RESULTS.md (between its markers; the rest of the file
is scripts/results.sh's): scripts/shipped-report.sh's tables and goals, and the equal-budget
comparison of scripts/budget-compare.sh with the goals it decides.

Usage: results_shipped.py SHIPPED_OUT_DIR BUDGET_OUT_DIR RESULTS.md
       results_shipped.py --carry OLD_RESULTS.md RESULTS.md
(--carry: copies the section from an earlier RESULTS.md into a rewritten one, so that rerunning
scripts/results.sh keeps it.)
"""
import os
import re
import sys

from diagnose_report import load  # a JSON file, or None where missing or unreadable

BEGIN, END = "<!-- shipped-model:begin -->", "<!-- shipped-model:end -->"
# The day the faithful cpu model stopped being the shipped one (docs/DIAGNOSIS.md).
FAITHFUL_RETIRED = "2026-12-15"


def read(path):
    with open(path) as f:
        return f.read().strip()


def budget_goals(budget):
    rows = []
    base = {m: load(os.path.join(budget, f"{m}.eval.json")) for m in ("mmst", "shipped", "covernet4", "mtp16")}
    for ours, label in (("mmst", "MMST at the same budget"), ("shipped", "the shipped model")):
        if not base[ours]:
            continue
        for other, name in (("covernet4", "CoverNet eps 4"), ("mtp16", "MTP 16 modes")):
            if not base[other]:
                continue
            for k in ("5", "10"):
                a, b = base[ours]["minADE"][k], base[other]["minADE"].get(k)
                if b is None:
                    continue
                rows.append((f"minADE_{k}: {label} better than {name}", a < b, f"{a:.2f} against {b:.2f}"))
    return rows


def splice(results, block):
    """Puts BLOCK (a list of lines from BEGIN to END) into RESULTS.md, in place of an earlier one or
    after the title."""
    text = read(results) + "\n" if os.path.exists(results) else "# Results\n"
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + "\n".join(block) + rest.split(END, 1)[1]
    else:
        title, _, rest = text.partition("\n")
        text = title + "\n\n" + "\n".join(block) + "\n" + rest
    with open(results, "w") as f:
        f.write(text)


def carry(old, results):
    text = read(old) if os.path.exists(old) else ""
    if BEGIN not in text or END not in text:
        return
    inner = text.split(BEGIN, 1)[1].split(END, 1)[0]
    # The carried block's word on the sections after it follows the report it now sits above.
    inner = re.sub(r" The sections after this one are `scripts/results\.sh`'s report of .*$", "", inner, flags=re.M)
    inner = re.sub(r"(how the model was made: docs/DIAGNOSIS\.md, \"The shipped model\"\.)",
                   lambda m: m.group(1) + dated_sentence(read(results)), inner, count=1)
    splice(results, [BEGIN + inner + END])


def dated_sentence(rest):
    """What the sections after the shipped block (results.sh's report) are of."""
    dated = re.search(r"date (\d{4}-\d{2}-\d{2})", rest.split(END)[-1])
    if not dated:
        return ""
    return (f" The sections after this one are `scripts/results.sh`'s report of {dated.group(1)}: the models "
            "they name are those of that date" + (
                " (the model shipped then, the faithful `cpu` preset, is now `model/weights/mmst-cpu-faithful.mmst`)"
                if dated.group(1) < FAITHFUL_RETIRED else "") + ".")


def main():
    if sys.argv[1] == "--carry":
        carry(sys.argv[2], sys.argv[3])
        return
    shipped, budget, results = sys.argv[1:4]
    rest = read(results) if os.path.exists(results) else ""
    block = [BEGIN, "## The shipped model", "",
             "Written by `scripts/shipped-report.sh` (the model on the whole test split, the goals) and "
             "`scripts/budget-compare.sh` (the learned baselines at an equal training budget); "
             "how the model was made: docs/DIAGNOSIS.md, \"The shipped model\"." + dated_sentence(rest), "",
             "![training curve](figures/training-curve.png)", "",
             read(os.path.join(shipped, "report.md")), "",
             "The rows \"as served\" are what `mmst-server` answers by default: the on-road preference",
             "(`--onroad-candidates 4`) builds each answer from the model's draws that stay on the map's",
             "drivable layer (docs/DIAGNOSIS.md, \"On-road preference\"); \"the model's own draws\" is the same",
             "checkpoint with it off (`--onroad-candidates 1`, the paper's iid samples).", ""]
    table = os.path.join(budget, "table.md")
    if os.path.exists(table):
        block += ["### At an equal training budget", "",
                  "Each model trained from scratch on the same data for the same minutes (two runs at a time, one "
                  "LibTorch thread each), scored on the same first Berlin test windows; \"shipped\" is the shipped "
                  "model on those windows, with its own, longer budget (the `steps` and `train s` columns). Every row "
                  "is of the models' own draws or modes (no on-road preference), so the comparison is of the models "
                  "alone.", "",
                  read(table), ""]
        goals = budget_goals(budget)
        if goals:
            block += ["| goal (same windows) | met | measured |", "|---|---|---|"]
            block += [f"| {n} | {'yes' if m else 'NO'} | {w} |" for n, m, w in goals]
            block += [""]
    block.append(END)
    splice(results, block)


if __name__ == "__main__":
    main()
