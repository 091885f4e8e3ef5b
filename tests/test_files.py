"""Atomic writes: the rename made durable (its folder fsynced), and killed writers' leftovers removed."""

import os
import stat

import pytest

from synthsurg import files
from synthsurg.files import atomic_folder, atomic_write_text, remove_stale


@pytest.fixture
def synced(monkeypatch):
    """The kinds ('file', 'folder') of what synthsurg.files fsyncs, in order."""
    kinds = []
    real = os.fsync

    def fsync(fd):
        kinds.append("folder" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        real(fd)

    monkeypatch.setattr(files.os, "fsync", fsync)
    return kinds


def test_a_written_file_is_synced_then_its_folder(tmp_path, synced):
    atomic_write_text(tmp_path / "a.yaml", "x: 1\n")
    assert (tmp_path / "a.yaml").read_text() == "x: 1\n"
    assert synced == ["file", "folder"]


def test_a_finished_folder_is_renamed_then_its_parent_synced(tmp_path, synced):
    with atomic_folder(tmp_path / "v") as tmp:
        (tmp / "f").write_text("1")
    assert (tmp_path / "v" / "f").is_file() and synced == ["folder"]


def test_only_the_leftovers_of_killed_writers_are_removed(tmp_path):
    """A temporary file and folder of manifest.json's writers go; the file itself, another file's temporary and a
    name that only starts alike stay."""
    (tmp_path / ".manifest.json.k2j4.partial").write_text("half")
    (tmp_path / ".manifest.json.9x1.partial").mkdir()
    keep = [tmp_path / "manifest.json", tmp_path / ".config.yaml.k2j4.partial", tmp_path / ".manifest.json.keep"]
    for p in keep:
        p.write_text("1")
    remove_stale(tmp_path / "manifest.json")
    assert sorted(tmp_path.iterdir()) == sorted(keep)
