"""`simpilot study run STUDY --subject S01` flies a subject's sequence of a study (resuming where it stopped);
`simpilot study report STUDY` writes the study's report (`simpilot/study.py`)."""

from __future__ import annotations

import argparse

from ..data import resolve
from ..study import load_study, report, run_subject


def main(args: argparse.Namespace) -> int:
    study = load_study(resolve(args.study))
    if args.action == "run":
        outcome = run_subject(study, args.subject, input_mode=args.input, paced=not args.unpaced,
                              stick_path=args.stick, screen_path=args.display, folder=args.folder)
        print(f"{args.subject}: {outcome.flown} run(s) flown now, {outcome.skipped} flown before; table {outcome.table}")
        return 130 if outcome.left else 0
    for path in report(study, args.folder, args.out):
        print(f"wrote {path}")
    return 0
