"""The presets and textures are found from a source checkout, a built wheel and an editable install.

Both installs go into a fresh virtual environment that sees the running environment's packages (numpy,
mitsuba, setuptools, ...) through a .pth file but not its .pth files, so no other synthsurg install can
answer for the one under test. Nothing is fetched: the wheel is built without build isolation.
"""

import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import yaml

import synthsurg
from synthsurg.spec import SCENES_DIR, TEXTURES_DIR

REPO = Path(synthsurg.__file__).resolve().parent.parent
PROBE = ("import importlib.resources as r, synthsurg.spec as s, synthsurg.world.texture as t; "
         "print(s.__file__, s.SCENES_DIR, s.TEXTURES_DIR, r.files('synthsurg.scenes'), r.files('synthsurg.textures')); "
         "print(s.load_preset('beating-heart').name, t.load_maps('heart').albedo.shape)")


def _run(args, cwd: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{args}\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _source_copy(dst: Path) -> Path:
    """The files a build reads, copied, so that stale build/ files and parallel runs cannot leak in."""
    for name in ("synthsurg", "scenes", "textures"):
        shutil.copytree(REPO / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(REPO / name, dst / name)
    return dst


def _venv(path: Path) -> str:
    """A fresh venv whose python sees this environment's packages (a path list, not its .pth files)."""
    _run([sys.executable, "-m", "venv", "--without-pip", str(path)], path.parent)
    python = path / "bin" / "python"
    inner = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], path.parent).strip())
    outer = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    (inner / "_outer.pth").write_text("\n".join(sorted(outer)) + "\n")
    return str(python)


def _pip_install(python: str, *args: str) -> None:
    _run([python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--no-build-isolation",
          "--ignore-installed", *args], Path(python).parent)


def _probe(python: str, cwd: Path) -> tuple[list[Path], str]:
    paths, loaded = _run([python, "-c", PROBE], cwd).splitlines()
    return [Path(p).resolve() for p in paths.split()], loaded


def test_the_package_list_names_every_package_folder():
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "synthsurg").rglob("__init__.py")}
    assert listed == found | {"synthsurg.scenes", "synthsurg.textures"}


def test_a_source_checkout_finds_its_own_top_level_data():
    assert SCENES_DIR == REPO / "scenes" and TEXTURES_DIR == REPO / "textures"
    assert (SCENES_DIR / "mixed.yaml").is_file() and (TEXTURES_DIR / "heart_albedo.png").is_file()


def test_wheel_installs_with_its_data_and_generates(tmp_path: Path):
    src = _source_copy(tmp_path / "src")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-q", ".",
          "-w", str(tmp_path)], src)
    (wheel,) = tmp_path.glob("synthsurg-*.whl")
    shipped = set(zipfile.ZipFile(wheel).namelist())
    data = [f"synthsurg/scenes/{p.name}" for p in SCENES_DIR.glob("*.yaml")]
    data += [f"synthsurg/textures/{p.name}" for p in TEXTURES_DIR.glob("*.png")]
    assert len(data) > 10 and set(data) <= shipped
    assert "synthsurg-0.1.0.dist-info/licenses/LICENSE" in shipped

    venv = tmp_path / "venv"
    python = _venv(venv)
    _pip_install(python, str(wheel))
    paths, loaded = _probe(python, tmp_path)
    site = venv.resolve() / "lib"
    assert all(p.is_relative_to(site) for p in paths), paths
    assert [p.name for p in paths[1:]] == ["scenes", "textures"] * 2 and loaded == "beating-heart (1024, 1024, 3)"

    out = tmp_path / "out"
    _run([python, "-m", "synthsurg", "generate", "--n", "1", "--preset", "beating-heart", "--frames", "2",
          "--resolution", "160x128", "--spp", "1", "--out", str(out), "--quiet", "--variant", "llvm_ad_rgb"], tmp_path)
    assert (out / "config.yaml").is_file() and list(out.rglob("gt_*"))
    used = yaml.safe_load((out / "spec.yaml").read_text())
    assert [s["tissue"]["texture"] for s in used.values()] == ["heart"]  # a library texture, loaded from the venv


def test_editable_install_finds_the_top_level_folders(tmp_path: Path):
    src = _source_copy(tmp_path / "src").resolve()
    python = _venv(tmp_path / "venv")
    _pip_install(python, "-e", str(src))
    paths, loaded = _probe(python, tmp_path)
    # the package from the checkout; its data from the top-level folders, by both lookups
    assert paths == [src / "synthsurg" / "spec.py", src / "scenes", src / "textures", src / "scenes", src / "textures"]
    assert loaded == "beating-heart (1024, 1024, 3)"
