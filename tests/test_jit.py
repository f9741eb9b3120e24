"""The kernel cache is keyed by the whole source, so an edit to an inlined kernel recompiles."""

import os

import numba

from floedem import _jit


def test_hash_changes_with_any_source_file(tmp_path, monkeypatch):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    monkeypatch.setattr(_jit, "PACKAGE_ROOT", tmp_path)
    first = _jit.source_hash()
    assert _jit.source_hash() == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    assert _jit.source_hash() != first


def test_numba_uses_the_source_keyed_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert _jit.kernel_cache_dir().parent == tmp_path / "floedem" / "numba"
    if not os.environ.get("NUMBA_CACHE_DIR"):
        assert numba.config.CACHE_DIR.endswith(_jit.source_hash())
