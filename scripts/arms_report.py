#!/usr/bin/env python3
"""The report of an experiment whose trained arms are scored as served on held-out splits (runs_lib.sh
score_held_out, served_score): an introduction, report_lib.served_arms_table over the splits and arms
(paired against --reference), and for each --pair ARM=CONTROL a line of ARM's paired minFDE_6
difference from CONTROL on every split. Prints markdown.
Usage: arms_report.py --scores DIR --intro TEXT --machine TEXT [--reference ARM]
                      --split KEY=TITLE [--split ...] [--pair ARM=CONTROL ...] ARM [ARM...]
"""
import argparse
import sys

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from report_lib import paired_against, served_arms_table  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scores", required=True, help="the SPLIT-ARM-{samples,modes}.json(l) and SPLIT-cv.json folder")
    ap.add_argument("--intro", required=True)
    ap.add_argument("--machine", required=True)
    ap.add_argument("--reference", help="the arm every other is paired against in the table")
    ap.add_argument("--split", action="append", required=True, help="KEY=TITLE, in the table's order")
    ap.add_argument("--pair", action="append", default=[], help="ARM=CONTROL")
    ap.add_argument("arms", nargs="+")
    a = ap.parse_args()
    splits = tuple(tuple(s.split("=", 1)) for s in a.split)
    print(f"{a.intro} Machine: {a.machine}.\n")
    served_arms_table(a.scores, splits, a.arms, reference=a.reference)
    for pair in a.pair:
        arm, control = pair.split("=", 1)
        print("\n" + paired_against(a.scores, splits, control, arm))


if __name__ == "__main__":
    main()
