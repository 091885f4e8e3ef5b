"""Evaluation reports: `python -m synthsurg report RESULT.json ... --out DIR` (plots, a table, overlays).

It reads the JSON that `evaluate --json` and `points --json` write (their layout is docs/report.md) and,
for the overlay clips, the dataset through the evaluator's readers; it never runs a tracker.
"""
