"""Names and paths read from data files, checked before they are joined to a path.

A name (a file named in info.yaml, a case or video id in config.yaml) must be one path component: not
empty, no `/` or `\\`, not `.` or `..`, no NUL. A subset's subdir in config.yaml, and a path listed in
manifest.json, must be relative and lie inside the data folder (the dataset root) once resolved; a subdir
may be `.`, the data folder itself, as the reference tool reads it. Anything else is an InputError naming the file
and the field, so that no data file can make a reader look, or a writer write, outside its folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from synthsurg.errors import InputError


def is_name(value: Any) -> bool:
    """A single path component: a non-empty string without separators or NUL, not `.` or `..`."""
    return (isinstance(value, str) and value not in ("", ".", "..")
            and not any(c in value for c in ("/", "\\", "\0")))


def checked_name(value: Any, source: Path | str, field: str, what: str) -> str:
    """`value` if it is a single path component (see is_name), else an InputError naming the file and the
    field, e.g. `X/info.yaml: name_video '../x' is not a file name inside the video folder` (what: `a file
    name inside the video folder`)."""
    if not is_name(value):
        raise InputError(f"{source}: {field} {value!r:.80} is not {what}")
    return value


def is_within(path: Path, root: Path) -> bool:
    """`path` lies inside `root` (or is it), both resolved (symbolic links followed, `..` applied)."""
    try:
        Path(path).resolve().relative_to(Path(root).resolve())
    except ValueError:
        return False
    return True


def is_relative(value: Any) -> bool:
    """`value` is written as a relative path: a non-empty string, no NUL or backslash, not absolute."""
    return isinstance(value, str) and bool(value) and "\0" not in value and "\\" not in value \
        and not Path(value).is_absolute()


def is_inside(value: Any, root: Path) -> bool:
    """`value` is a relative path that resolves inside `root` or to `root` itself, such as `.` or `sub/folder`."""
    return is_relative(value) and is_within(Path(root) / value, root)


def checked_relative(value: Any, root: Path, source: Path | str, field: str) -> Path:
    """`root / value` for a relative path `value` that resolves inside `root`, else an InputError
    naming the file and the field."""
    if not isinstance(value, str) or not value or "\0" in value or "\\" in value:
        raise InputError(f"{source}: {field} {value!r:.80} is not a relative path inside {root}")
    rel = Path(value)
    if rel.is_absolute() or not is_within(root / rel, root) or (root / rel).resolve() == Path(root).resolve():
        raise InputError(f"{source}: {field} {value!r:.80} is not a relative path inside {root}")
    return root / rel
