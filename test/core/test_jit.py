"""The numba cache follows every source of the core, not only each kernel's own file."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from drill_twin.core import _jit


def test_the_hash_changes_with_any_core_source(tmp_path):
    core = Path(_jit.__file__).resolve().parent
    copy = tmp_path / "core"
    shutil.copytree(core, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert _jit.core_source_hash(copy) == _jit.core_source_hash()
    with open(copy / "rotor.py", "a") as fh:  # an edit of a module that integrate.py's kernels inline
        fh.write("\n# edited\n")
    assert _jit.core_source_hash(copy) != _jit.core_source_hash()


@pytest.mark.skipif(not _jit.HAVE_NUMBA or bool(os.environ.get("NUMBA_CACHE_DIR")),
                    reason="numba absent, or the user chose NUMBA_CACHE_DIR")
def test_kernels_cache_in_the_folder_of_this_exact_core():
    import numba

    assert Path(numba.config.CACHE_DIR).name == f"numba-{_jit.core_source_hash()}"
