"""Mitsuba import and variant choice; the only place that knows where drjit finds libLLVM.

drjit's LLVM backend needs a libLLVM it accepts: Debian's LLVM 15 aborts on glossy BSDFs under a
spot light ("Cannot select ... fmaximum"), LLVM 19 works. If DRJIT_LIBLLVM_PATH is unset we point it
at an installed LLVM 19 before the first import.
"""

from __future__ import annotations

import glob
import os

from synthsurg.errors import InputError

LLVM_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", "/usr/lib/aarch64-linux-gnu/libLLVM-19.so",
                   "/usr/lib/llvm-19/lib/libLLVM.so", "/usr/lib/*/libLLVM.so.19*")
VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb", "scalar_rgb")


def find_libllvm() -> str | None:
    for pattern in LLVM_CANDIDATES:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def import_mitsuba(variant: str = "auto"):
    """Import mitsuba with `variant` set: auto = cuda_ad_rgb if a CUDA device works, else llvm_ad_rgb."""
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        path = find_libllvm()
        if path:
            os.environ["DRJIT_LIBLLVM_PATH"] = path
    try:
        import mitsuba as mi
    except ImportError as e:
        raise InputError("rendering needs Mitsuba 3: pip install -e '.[render]'") from e
    if variant == "auto":
        for v in ("cuda_ad_rgb", "llvm_ad_rgb"):
            try:
                mi.set_variant(v)
                return mi
            except (ImportError, AttributeError, RuntimeError):
                continue
        raise InputError("no Mitsuba variant works: install Debian's libllvm19 (apt-get install libllvm19) "
                         "or set DRJIT_LIBLLVM_PATH")
    if variant not in VARIANTS:
        raise InputError(f"--variant must be auto or one of {', '.join(VARIANTS)}, got {variant!r}")
    try:
        mi.set_variant(variant)
    except (ImportError, AttributeError, RuntimeError) as e:
        raise InputError(f"Mitsuba variant {variant} is not usable here: {e}") from e
    return mi
