"""Where the shipped data lives: the scene presets (scenes/) and the texture library (textures/).

In the repository both are top-level folders; pyproject.toml maps them to the packages
`synthsurg.scenes` and `synthsurg.textures`, so a wheel carries them inside the package.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent


def data_dir(name: str) -> Path:
    """The folder of shipped data `name` ("scenes" or "textures").

    A source checkout (run from its root, or an editable install) has it beside the package; that is
    looked at first, so another install's import finder cannot answer for this checkout. An installed
    wheel has it as the package `synthsurg.<name>`, found by importlib.resources.
    """
    beside = _ROOT / name
    if (_ROOT / "pyproject.toml").is_file() and (beside / "__init__.py").is_file():
        return beside
    return Path(str(resources.files(f"synthsurg.{name}")))
