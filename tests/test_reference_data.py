"""The SurgT paper's figures shipped in the repository load safely and hold what the benchmarks read."""

import importlib.util
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
FIGURES = REPO / "benchmarks" / "reference" / "surgt_paper_figures.yaml"

# each case preset and the paper's case it imitates (docs/presets.md)
CASES = {"rigid-cadaver": ("test", "case_1"), "kidney-probe": ("validation", "case_2"),
         "nephrectomy-lowres": ("validation", "case_3"), "beating-heart": ("test", "case_4"),
         "handheld-abdomen": ("test", "case_5")}
STATS = ("vel_2d_px_per_frame", "vel_3d_mm_per_frame", "distance_range_mm", "ignore_pct", "discontinuities", "ncc")


def test_figures_load_and_hold_every_preset_case():
    paper = yaml.safe_load(FIGURES.read_text())
    for preset, (subset, case) in CASES.items():
        row = paper["dataset_characteristics"][subset][case]
        for key in STATS:
            assert isinstance(row[key], (int, float)), (preset, key)
        if subset == "test":
            csrt = paper["csrt_test_cases"][case]
            assert 0 <= csrt["rob_2d"] <= 1 and 0 <= csrt["acc_2d"] <= 1, preset


def test_figures_match_the_paper_abstract():
    # the abstract states these EAO scores (test subset): ICVS-2Ai 0.617, Jmees 0.583, CSRT 0.563
    test = yaml.safe_load(FIGURES.read_text())["results"]["test"]
    assert (test["ICVS-2Ai"]["eao"], test["Jmees"]["eao"], test["CSRT"]["eao"]) == (0.617, 0.583, 0.563)


def test_benchmarks_default_to_the_shipped_figures():
    spec = importlib.util.spec_from_file_location("presets_vs_paper", REPO / "benchmarks" / "presets_vs_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.PAPER == FIGURES
    assert module.MATCH == CASES
