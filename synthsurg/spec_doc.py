"""docs/spec.md, the reference of every spec key, made from the spec dataclasses (tests check it is current).

    python -m synthsurg.spec_doc [--out docs/spec.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import typing
from pathlib import Path

from synthsurg import spec as s

# the unit a key's name ends in; the longer endings first
UNITS = (("_mm2_s", "mm²/s"), ("_mm_s", "mm/s"), ("_per_mm", "1/mm"), ("_per_min", "1/min"), ("_mm", "mm"),
         ("_px", "px"), ("_hz", "Hz"), ("_deg", "deg"), ("_frames", "frames"), ("_s", "s"))

HEADER = """# Spec reference

Every key of a scene spec, made from the dataclasses in `synthsurg/spec.py` by `python -m synthsurg.spec_doc`
(do not edit by hand). A preset YAML in `scenes/` states only the keys that differ from these defaults, as
`section: {key: value}`; `generate --set section.key=value` sets one on the command line. A range is a pair
`[low, high]` drawn per video (a single number fixes it); values outside the allowed range are refused.
"""


def unit(key: str) -> str:
    return next((u for end, u in UNITS if key.endswith(end)), "")


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else str(v)


def _type(hint) -> str:
    return "range" if typing.get_origin(hint) is tuple else hint.__name__


def row(key: str, hint, f: dataclasses.Field) -> str:
    """One table row: key, type, unit, allowed values, default, what it does."""
    lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
    choices = s._CHOICES.get(tuple(key.split(".")))
    allowed = ", ".join(choices) if choices else (f"{_value(lo)} to {_value(hi)}" if lo is not None else "")
    default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    cells = (f"`{key}`", _type(hint), unit(key), allowed, f"`{_value(default)}`", f.metadata.get("doc", ""))
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _about(cls) -> str:
    """A section's class docstring on one line (none where dataclasses made one up from the signature)."""
    doc = cls.__doc__ or ""
    return "" if doc.startswith(cls.__name__ + "(") else " ".join(doc.split())


def render() -> str:
    lines = [HEADER]
    hints = typing.get_type_hints(s.SceneSpec)
    fields = s.spec_fields()
    sections = [("top level", "", [k for k in fields if "." not in k])]
    sections += [(f"`{name}`", _about(cls), [k for k in fields if k.startswith(name + ".")])
                 for name, cls in hints.items() if dataclasses.is_dataclass(cls)]
    for title, about, keys in sections:
        lines += [f"## {title}", ""] + ([about, ""] if about else [])
        lines += ["| key | type | unit | allowed | default | what it does |", "|---|---|---|---|---|---|"]
        lines += [row(k, *fields[k]) for k in keys] + [""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/spec.md"))
    args = ap.parse_args(argv)
    args.out.write_text(render(), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
