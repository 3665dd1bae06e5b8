"""trt_common.jit: the kernels' cache stamp, and which functions get the package locator."""

import pathlib

from trt_common import jit


def test_stamp_changes_with_any_file(tmp_path):
    a, b = tmp_path / 'a.py', tmp_path / 'b.py'
    a.write_text('x = 1\n')
    b.write_text('y = 2\n')
    s0 = jit.sources_stamp([a, b])
    assert jit.sources_stamp([a, b]) == s0
    b.write_text('y = 3\n')
    assert jit.sources_stamp([a, b]) != s0


def test_other_files_keep_numba_locators(tmp_path):
    """A function outside the packages is not given the package locator."""
    f = tmp_path / 'elsewhere.py'
    f.write_text('def g():\n    return 1\n')
    ns = {}
    exec(compile(f.read_text(), str(f), 'exec'), ns)
    assert jit.PackageCacheLocator.from_function(ns['g'], str(f)) is None
    here = pathlib.Path(jit.__file__)
    assert jit.PackageCacheLocator.from_function(jit.njit, str(here)) is not None
