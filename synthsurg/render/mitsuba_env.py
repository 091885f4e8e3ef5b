"""Mitsuba import and variant choice; the only place that knows where drjit finds libLLVM.

drjit's LLVM backend needs a libLLVM it accepts: Debian's LLVM 15 aborts on glossy BSDFs under a
spot light ("Cannot select ... fmaximum"), LLVM 19 works. If DRJIT_LIBLLVM_PATH is unset we point it
at an installed LLVM 19 before the first import. check_libllvm refuses, before any rendering and without
loading drjit, a libLLVM that drjit would load and that is too old.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import glob
import os
import re

from synthsurg.errors import InputError

LLVM_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", "/usr/lib/aarch64-linux-gnu/libLLVM-19.so",
                   "/usr/lib/llvm-19/lib/libLLVM.so", "/usr/lib/*/libLLVM.so.19*")
VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb", "scalar_rgb")
MIN_LLVM_MAJOR = 19
# where drjit looks when DRJIT_LIBLLVM_PATH is unset and the loader finds no libLLVM.so (drjit-core's
# jitc_find_library: the last match in natural order, regular files before symlinks)
DRJIT_LLVM_GLOB = "/usr/lib/x86_64-linux-gnu/libLLVM*.so.*"


def find_libllvm() -> str | None:
    for pattern in LLVM_CANDIDATES:
        hits = sorted(glob.glob(pattern))
        if hits:
            return hits[0]
    return None


def _natural_key(path: str) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path)]


def _on_loader_path(name: str) -> str | None:
    try:
        return ctypes.CDLL(name)._name
    except OSError:
        return None


def drjit_libllvm() -> str | None:
    """The libLLVM that drjit will load after import_mitsuba: DRJIT_LIBLLVM_PATH (set to an LLVM 19 there when
    unset and one is installed), else libLLVM.so on the loader's path, else drjit's own glob."""
    path = os.environ.get("DRJIT_LIBLLVM_PATH") or find_libllvm()
    if path:
        return path
    on_path = _on_loader_path("libLLVM.so")
    if on_path:
        return on_path
    hits = sorted(glob.glob(DRJIT_LLVM_GLOB), key=_natural_key)
    files = [h for h in hits if not os.path.islink(h)]
    return (files or hits or [None])[-1]


def llvm_major(path: str) -> int | None:
    """The major version of the libLLVM at `path`: LLVMGetVersion (LLVM 16 and later); for older ones the
    number in the file's name; None where neither tells."""
    lib = ctypes.CDLL(path)
    if hasattr(lib, "LLVMGetVersion"):
        parts = [ctypes.c_uint() for _ in range(3)]
        lib.LLVMGetVersion(*(ctypes.byref(p) for p in parts))
        return parts[0].value
    found = re.search(r"libLLVM[-.](?:so\.)?(\d+)", os.path.basename(os.path.realpath(path)))
    return int(found.group(1)) if found and int(found.group(1)) < 16 else None


def check_libllvm(variant: str) -> None:
    """InputError (one line naming the fix) if `variant` would render with drjit's LLVM backend and the
    libLLVM drjit loads is older than MIN_LLVM_MAJOR (older ones abort the process mid-render). auto counts as
    LLVM unless this machine has a CUDA driver."""
    if variant not in ("auto", "llvm_ad_rgb") or (variant == "auto" and ctypes.util.find_library("cuda")):
        return
    path = drjit_libllvm()
    if path is None:
        return  # no LLVM at all: import_mitsuba says so
    source = " (DRJIT_LIBLLVM_PATH)" if os.environ.get("DRJIT_LIBLLVM_PATH") else ""
    try:
        major = llvm_major(path)
    except OSError as e:
        raise InputError(f"drjit cannot load libLLVM {path}{source}: {' '.join(str(e).split())}; "
                         f"apt-get install libllvm{MIN_LLVM_MAJOR}, or point DRJIT_LIBLLVM_PATH at a libLLVM "
                         f"{MIN_LLVM_MAJOR} or newer") from None
    if major is None or major < MIN_LLVM_MAJOR:
        seen = f"LLVM {major}" if major is not None else "an LLVM older than 16"
        raise InputError(f"drjit would load {seen} from {path}{source}, which aborts on this renderer's scenes; "
                         f"apt-get install libllvm{MIN_LLVM_MAJOR}, or point DRJIT_LIBLLVM_PATH at a libLLVM "
                         f"{MIN_LLVM_MAJOR} or newer")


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
                if v == "llvm_ad_rgb":
                    check_libllvm(v)  # a CUDA library without a working device falls back here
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
