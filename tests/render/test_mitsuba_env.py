"""A libLLVM too old for drjit is refused before any rendering, with one line naming the fix."""

import ctypes
import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from synthsurg.errors import InputError
from synthsurg.render import mitsuba_env as me

FIX = "apt-get install libllvm19, or point DRJIT_LIBLLVM_PATH at a libLLVM 19 or newer"


def _no_llvm_library(tmp_path: Path, name: str) -> str:
    """A real shared library without LLVMGetVersion (libz), under an LLVM-like name."""
    ctypes.CDLL("libz.so.1")  # loaded, so /proc/self/maps names its file

    libz = next(line.split()[-1] for line in Path("/proc/self/maps").read_text().splitlines()
                if "libz.so" in line)
    path = tmp_path / name
    shutil.copy(libz, path)
    return str(path)


def _generate(tmp_path: Path, llvm: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "DRJIT_LIBLLVM_PATH": llvm}
    return subprocess.run([sys.executable, "-m", "synthsurg", "generate", "--n", "1", "--variant", "llvm_ad_rgb",
                           "--out", str(tmp_path / "ds")],
                          env=env, capture_output=True, text=True, timeout=120, cwd=Path(me.__file__).parents[2])


def test_an_old_llvm_exits_2_with_one_line_before_anything_is_written(tmp_path):
    # the LLVMs older than 19 installed here (Debian's 14 and 15 where present), and one that always is: a
    # library without LLVMGetVersion named as LLVM 15
    old = sorted(glob.glob("/usr/lib/*/libLLVM-1[0-8].so"))
    old.append(_no_llvm_library(tmp_path, "libLLVM-15.so.1"))
    for path in old:
        major = int(Path(path).name.split("-")[1].split(".")[0])
        done = _generate(tmp_path, path)
        assert done.returncode == 2, (path, done.stderr)
        assert done.stderr == (f"error: drjit would load LLVM {major} from {path} (DRJIT_LIBLLVM_PATH), which aborts "
                               f"on this renderer's scenes; {FIX}\n"), path
        assert not (tmp_path / "ds").exists()


def test_a_library_that_does_not_load_or_tells_no_version(tmp_path):
    done = _generate(tmp_path, str(tmp_path / "missing.so"))
    assert done.returncode == 2 and done.stderr.startswith(f"error: drjit cannot load libLLVM {tmp_path}/missing.so "
                                                          "(DRJIT_LIBLLVM_PATH): ")
    assert done.stderr.endswith(f"; {FIX}\n") and done.stderr.count("\n") == 1
    unnamed = _no_llvm_library(tmp_path, "libsomething.so")
    assert me.llvm_major(unnamed) is None
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DRJIT_LIBLLVM_PATH", unnamed)
        with pytest.raises(InputError, match="would load an LLVM older than 16 from"):
            me.check_libllvm("llvm_ad_rgb")
        me.check_libllvm("scalar_rgb")  # renders without LLVM: nothing to check


def test_the_llvm_this_project_needs_passes(monkeypatch):
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    path = me.drjit_libllvm()
    assert path is not None and me.llvm_major(path) >= 19  # CI installs libllvm19; LLVMGetVersion says so
    me.check_libllvm("llvm_ad_rgb")


def test_drjit_search_order(tmp_path, monkeypatch):
    """Unset DRJIT_LIBLLVM_PATH and no LLVM 19 candidate: libLLVM.so on the loader's path, else the last
    of drjit's glob in natural order, regular files before symlinks."""
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    monkeypatch.setattr(me, "find_libllvm", lambda: None)
    monkeypatch.setattr(me, "_on_loader_path", lambda name: None)
    for name in ("libLLVM-9.so.1", "libLLVM-14.so.1", "libLLVM-15.so.1"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "libLLVM-16.so.1").symlink_to(tmp_path / "libLLVM-9.so.1")
    monkeypatch.setattr(me, "DRJIT_LLVM_GLOB", str(tmp_path / "libLLVM*.so.*"))
    assert me.drjit_libllvm() == str(tmp_path / "libLLVM-15.so.1")  # 15 after 9 and 14; the link 16 comes last
    (tmp_path / "libLLVM.so.19.1").write_bytes(b"")
    assert me.drjit_libllvm() == str(tmp_path / "libLLVM.so.19.1")  # "." sorts after "-", as in drjit
    monkeypatch.setattr(me, "_on_loader_path", lambda name: "/opt/llvm/libLLVM.so")
    assert me.drjit_libllvm() == "/opt/llvm/libLLVM.so"
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", "/x/libLLVM-17.so")
    assert me.drjit_libllvm() == "/x/libLLVM-17.so"
