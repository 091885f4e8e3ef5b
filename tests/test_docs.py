"""The README, the documents and the examples' READMEs: every relative link leads to a file of the repository,
and none quotes a commit hash or a path of a development machine (history belongs in the CHANGELOG, by date)."""

import re
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
DOCS = sorted([REPO / "README.md", REPO / "CHANGELOG.md", REPO / "benchmarks" / "README.md",
               REPO / "benchmarks" / "reference" / "README.md", *(REPO / "docs").glob("*.md"),
               *(REPO / "examples").glob("**/*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")  # [text](target) and ![alt](target)
HASH = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")  # hex with a letter and a digit
MACHINE = re.compile(r"/work/|\.\./shared/|/tmp/|/root/|/home/")


def relative_links(text: str) -> list[str]:
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:|#", t)]


def test_link_and_token_patterns():
    assert relative_links("see [a](docs/a.md#x), ![b](b.png), [c](https://x.org/y) and [d](#top)") == \
        ["docs/a.md#x", "b.png"]
    assert HASH.findall("at a3a9d76, 0.9123456 and 2026-12-18; deadbeef, 1234567, 10.1016") == ["a3a9d76"]
    assert MACHINE.search("`../shared/reference/x.yaml`") and not MACHINE.search("tests/format/real_clip/")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_relative_links_resolve(doc: Path):
    missing = [t for t in relative_links(doc.read_text()) if not (doc.parent / t.split("#")[0]).exists()]
    assert not missing, f"{doc.name}: links to missing files {missing}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_no_commit_hashes_or_machine_paths(doc: Path):
    text = doc.read_text()
    assert not HASH.findall(text), f"{doc.name}: commit-hash-like tokens {sorted(set(HASH.findall(text)))}"
    assert not MACHINE.findall(text), f"{doc.name}: machine paths {sorted(set(MACHINE.findall(text)))}"


def test_readme_is_short():
    assert len((REPO / "README.md").read_text().splitlines()) <= 200


def test_licence_and_citation():
    licence = (REPO / "LICENSE").read_text()
    assert all(line in licence for line in ("Apache License", "Version 2.0, January 2004", "END OF TERMS AND CONDITIONS"))
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["license"] == "Apache-2.0" and cff["type"] == "software"
    assert "10.1016/j.media.2023.102985" in [r.get("doi") for r in cff["references"]]  # the SurgT paper
