"""The compiled rollout kernel: the closed-loop NARX free run as one C loop per maneuver.

A free run is sequential in time, so from Python every step pays the interpreter and array-library
overhead of a dozen small operations (about 12 us with NumPy for a 96-centre ROM, where the
arithmetic takes well under one). ``kernel.c`` runs the whole loop in C instead: the same float64
map, the distances summed directly. It is compiled on first use with the system C compiler
(``$CC``, else ``cc``) into a per-user cache (``$RBFNET_CACHE``, else ``$XDG_CACHE_HOME/rbfnet``,
else ``~/.cache/rbfnet``), keyed by a hash of the source, the flags and the CPU, and loaded with
:mod:`ctypes`. Batches are split over threads (the call releases the GIL).

Without a compiler, or with ``RBFNET_KERNEL=0``, :func:`load` returns None and
:meth:`rbfnet.narx.NARX.rollout_fast` runs :class:`rbfnet.narx.NumpyMap`: the same results, slower. A
kernel that cannot be built says so once, with the compiler's reason (a ``RuntimeWarning``); one
disabled by ``RBFNET_KERNEL=0`` does not. The tuning flags are probed: each is used only where the
compiler accepts it (GCC and clang, x86 and ARM).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

__all__ = ["available", "load", "rollout", "steady", "flags", "build", "compiler"]

SOURCE = Path(__file__).with_name("kernel.c")
# -ffast-math lets GCC vectorise exp() with glibc's libmvec and reassociate the head's sums; the
# results differ from the NumPy path by rounding only (tested to 1e-12)
FLAGS = ["-O3", "-ffast-math", "-fPIC", "-shared"]
#: tuning flags, each used only where the compiler accepts it (the first of each group that it
#: accepts): the host CPU's instructions (-march=native on x86 and GCC, -mcpu=native where ARM
#: compilers want it), and 256-bit vectors on x86 (some CPUs, e.g. AMD Zen 1, default to 128 and
#: run 15 % slower; an x86-only GCC flag that clang and ARM compilers refuse)
TUNING = [("-march=native", "-mcpu=native"), ("-mprefer-vector-width=256",)]

_lib: ctypes.CDLL | None = None
_tried = False
_error: str | None = None


def _cache_dir() -> Path:
    if os.environ.get("RBFNET_CACHE"):
        return Path(os.environ["RBFNET_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rbfnet"


def _cpu_id() -> str:
    """What -march=native depends on: the CPU's flags (a shared home on a mixed cluster stays safe)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                return line
    except OSError:
        pass
    return platform.processor() + platform.machine()


def _accepts(cc: str, flag: str) -> bool:
    """Whether ``cc`` compiles an empty C file with ``flag`` and no warning about it."""
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "probe.c"
        src.write_text("int rbfnet_probe;\n")
        try:
            proc = subprocess.run(
                [cc, flag, "-Werror", "-c", str(src), "-o", str(Path(d) / "probe.o")],
                capture_output=True,
                text=True,
                timeout=60,
            )
        except (OSError, subprocess.TimeoutExpired):
            return False
        return proc.returncode == 0


def flags(cc: str) -> list[str]:
    """The compile flags for ``cc``: :data:`FLAGS` and the :data:`TUNING` flags it accepts."""
    out = FLAGS[:1]
    for group in TUNING:
        out += next(([f] for f in group if _accepts(cc, f)), [])
    return out + FLAGS[1:]


def compiler() -> str | None:
    """The system C compiler: ``$CC``, else ``cc`` or ``gcc`` on the path (None without one)."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def build(stem: str, files: dict[str, str | bytes], main: str, cc: str, flags: list[str]) -> Path:
    """A shared library of ``files`` (name -> text; ``main`` is the one compiled, the others its
    includes) in the cache, keyed by a hash of every file, the compiler, its flags and the CPU:
    built once, in a temporary folder, and renamed into place, so that a concurrent process never
    loads a half-written file. OSError with the compiler's message when it fails."""
    h = hashlib.sha256(" ".join([cc, *flags]).encode() + _cpu_id().encode())
    for name in sorted(files):
        text = files[name]
        h.update(name.encode() + b"\0" + (text.encode() if isinstance(text, str) else text) + b"\0")
    target = _cache_dir() / f"{stem}-{h.hexdigest()[:16]}.so"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as d:
        for name, text in files.items():
            (Path(d) / name).write_bytes(text.encode() if isinstance(text, str) else text)
        tmp = Path(d) / f"{stem}.so"
        proc = subprocess.run(
            [cc, *flags, f"-I{d}", "-o", str(tmp), str(Path(d) / main), "-lm"], capture_output=True, text=True
        )
        if proc.returncode != 0:
            raise OSError(f"{cc} failed on {main}: {proc.stderr.strip()[:500]}")
        os.replace(tmp, target)
    return target


def _build(cc: str) -> Path:
    return build("kernel", {"kernel.c": SOURCE.read_bytes()}, "kernel.c", cc, flags(cc))


def load() -> ctypes.CDLL | None:
    """The compiled kernel, building it on first use; None if disabled or it cannot be built."""
    global _lib, _tried, _error
    if os.environ.get("RBFNET_KERNEL", "1") == "0":
        return None
    if _tried:
        return _lib
    _tried = True
    cc = compiler()
    if cc is None:
        _error = "no C compiler (set $CC or install gcc)"
        _warn()
        return None
    try:
        lib = ctypes.CDLL(str(_build(cc)))
    except OSError as exc:
        _error = str(exc)
        _warn()
        return None
    d, lg = ctypes.POINTER(ctypes.c_double), ctypes.c_long
    lib.rbfnet_rollout.restype = ctypes.c_int
    lib.rbfnet_rollout.argtypes = [lg] * 9 + [d] * 7 + [ctypes.c_double, d, ctypes.POINTER(lg)]
    lib.rbfnet_steady.restype = ctypes.c_int
    lib.rbfnet_steady.argtypes = [lg] * 8 + [d] * 6 + [lg, ctypes.c_double, d]
    _lib = lib
    return _lib


def _warn() -> None:
    """Once per process (load() builds once): free runs go on, slower, and the user is told why."""
    warnings.warn(
        f"rbfnet: the compiled rollout kernel is not used ({_error.splitlines()[0][:300]}); free runs take "
        "the slower NumPy path with the same results (RBFNET_KERNEL=0 silences this)",
        RuntimeWarning,
        stacklevel=3,
    )


def available() -> bool:
    """Whether free runs on the CPU use the compiled kernel."""
    return load() is not None


def why_unavailable() -> str | None:
    """The reason the kernel is not used (None when it is)."""
    if os.environ.get("RBFNET_KERNEL", "1") == "0":
        return "disabled by RBFNET_KERNEL=0"
    return None if available() else _error


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def rollout(
    u_pad: np.ndarray,
    y0: np.ndarray,
    *,
    n: int,
    lead: int,
    ry: int,
    ru: int,
    c: np.ndarray,
    w: np.ndarray,
    W: np.ndarray,
    L: np.ndarray,
    bias: np.ndarray,
    bound: float | None,
    threads: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Free runs of the map described in ``kernel.c``.

    Args:
        u_pad: (B, T + n - 1, m) standardised inputs with the steady past (n - 1 copies of u[0]) in front.
        y0: (B, p) steady start.
        n, lead, ry, ru: lags, input lead, output and input entries the RBF layer sees.
        c, w: (ry + ru, K) centres and inverse squared widths, transposed.
        W: (p, K) head; L: (p, D) linear term; bias: (p,).
        bound: stop a maneuver at |y| > bound (None: never).
        threads: maneuvers are split over this many threads.

    Returns:
        out (B, T, p), and bad (B,): for each maneuver the first step beyond the bound, or -1.
    """
    lib = load()
    if lib is None:
        raise RuntimeError(f"the rollout kernel is unavailable: {why_unavailable()}")
    f64 = np.float64
    u_pad, y0 = np.ascontiguousarray(u_pad, f64), np.ascontiguousarray(y0, f64)
    c, w, W, L, bias = (np.ascontiguousarray(a, f64) for a in (c, w, W, L, bias))
    B, T_pad, m = u_pad.shape
    p, K = W.shape
    S = T_pad - n  # steps: T - 1 predictions after the start
    out = np.empty((B, S + 1, p))
    bad = np.empty(B, dtype=np.dtype(ctypes.c_long))
    lim = float("inf") if bound is None else float(bound)

    def run(lo: int, hi: int) -> int:
        return lib.rbfnet_rollout(
            hi - lo,
            S,
            m,
            p,
            n,
            lead,
            ry,
            ru,
            K,
            _ptr(u_pad[lo:hi]),
            _ptr(y0[lo:hi]),
            _ptr(c),
            _ptr(w),
            _ptr(W),
            _ptr(L),
            _ptr(bias),
            lim,
            _ptr(out[lo:hi]),
            bad[lo:hi].ctypes.data_as(ctypes.POINTER(ctypes.c_long)),
        )

    threads = max(1, min(threads, B))
    if threads == 1:
        codes = [run(0, B)]
    else:
        cuts = np.linspace(0, B, threads + 1).astype(int)
        with ThreadPoolExecutor(threads) as pool:
            codes = list(pool.map(run, cuts[:-1], cuts[1:]))
    if any(codes):
        raise MemoryError("the rollout kernel could not allocate its work arrays")
    return out, bad


def steady(
    us: np.ndarray,
    *,
    n: int,
    lead: int,
    ry: int,
    ru: int,
    c: np.ndarray,
    w: np.ndarray,
    W: np.ndarray,
    L: np.ndarray,
    bias: np.ndarray,
    iterations: int = 50,
    tol: float = 1e-12,
) -> np.ndarray:
    """Steady outputs (B, p) at standardised inputs us (B, m): the map's fixed point, solved in C as
    :class:`rbfnet.narx.FixedPoint` solves it (``kernel.c``, ``rbfnet_steady_one``: the FMU's too).
    The weights are as :func:`rollout` takes them."""
    lib = load()
    if lib is None:
        raise RuntimeError(f"the rollout kernel is unavailable: {why_unavailable()}")
    f64 = np.float64
    us = np.ascontiguousarray(us, f64)
    c, w, W, L, bias = (np.ascontiguousarray(a, f64) for a in (c, w, W, L, bias))
    B, m = us.shape
    p, K = W.shape
    y = np.empty((B, p))
    if lib.rbfnet_steady(
        B, m, p, n, lead, ry, ru, K, *map(_ptr, (us, c, w, W, L, bias)), int(iterations), float(tol), _ptr(y)
    ):
        raise MemoryError("rbfnet_steady: out of memory")
    return y
