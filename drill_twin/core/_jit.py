"""Optional numba acceleration.

The physics is written once, as scalar functions that numba compiles (``cache=True``, so the cost is paid once per
machine). Without numba the same functions run as plain Python: correct, about 50x slower.

numba validates a cached kernel against its own source file only, so a kernel in ``integrate.py`` would keep
running an old ``rotor.py`` or ``vibration.py`` after an edit. The cache therefore lives in a folder named after a
hash of every source file of ``drill_twin/core`` (unless ``NUMBA_CACHE_DIR`` is set): any change to the core is a
new folder, and the folders of older sources are removed.
"""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path


def core_source_hash(folder: Path | None = None) -> str:
    """sha256 (first 16 hex digits) of the Python sources of ``folder`` (default: the core), in name order."""
    h = hashlib.sha256()
    for path in sorted((folder or Path(__file__).resolve().parent).glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> Path | None:
    """A writable cache folder for this exact core: next to the sources, else under the user's cache."""
    tag = f"numba-{core_source_hash()}"
    here = Path(__file__).resolve().parent / "__pycache__"
    user = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "drill_twin"
    for base in (here, user):
        try:
            (base / tag).mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(base / tag, os.W_OK):
            for old in base.glob("numba-*"):  # kernels of older sources can never be used again
                if old.name != tag:
                    shutil.rmtree(old, ignore_errors=True)
            return base / tag
    return None

try:  # pragma: no cover - exercised by whichever environment runs the tests
    if os.environ.get("DRILL_TWIN_NO_JIT"):
        raise ImportError("disabled by DRILL_TWIN_NO_JIT")
    import numba as _numba

    HAVE_NUMBA = True
    if not os.environ.get("NUMBA_CACHE_DIR"):
        _dir = _cache_dir()
        if _dir is not None:
            _numba.config.CACHE_DIR = str(_dir)  # read when each kernel below enables its cache

    def njit(*args, **kwargs):
        kwargs.setdefault("cache", True)
        kwargs.setdefault("fastmath", False)  # keep IEEE semantics: results are bit-reproducible
        kwargs.setdefault("error_model", "numpy")  # x/0 -> inf/nan (caught as a numerical fault), no Python check
        return _numba.njit(*args, **kwargs)

    def kernel(*args, **kwargs):
        """:func:`njit` for a kernel function that allocates nothing (no array, list or dict; it takes its arrays
        from the caller): compiled without numba's reference counting (``_nrt=False``). Every call of a compiled
        function with array arguments otherwise increments and decrements their reference counts with atomic
        instructions, as does every array passed to an inlined function in a loop: at 200 string nodes that was
        half of a step's time (about 4 us of 8), and in the batch engine both threads contend for the one count
        of the arrays whose rows they step (MODEL.md 7.6). numba refuses to compile such a function if it does
        allocate."""
        kwargs.setdefault("_nrt", False)
        return njit(*args, **kwargs)

    prange = _numba.prange
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f

    kernel = njit
    prange = range
