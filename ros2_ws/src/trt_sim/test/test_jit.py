"""trt_sim.jit: the graph's numba kernels are cached under a stamp of all their packages' files."""

import pathlib

from trt_sim import jit


def test_every_kernel_uses_the_package_locator():
    """Kernels of both packages (and ones that call across files) cache with the package stamp."""
    from trt_control import conversions as ccv
    from trt_control.controller import active_kernel
    from trt_control.estimator import filter_kernel, step_kernel
    from trt_sim import cdr_jit, conversions, integrator, plant, rotations, sensors

    kernels = [active_kernel, filter_kernel, step_kernel, ccv._write_attitude, ccv._write_status,
               cdr_jit.read_tail, conversions._write_truth, integrator.run_steps,
               plant.command_ok, rotations.euler_into, sensors.imu_state_kernel]
    for k in kernels:
        locator = k._cache._impl._locator
        assert isinstance(locator, jit.PackageCacheLocator), k
        assert locator.get_source_stamp() == jit.sources_stamp()


def test_stamp_follows_every_package_file():
    """Both packages' modules (kernels and their callees) are in the stamp."""
    names = {p.name for p in jit.package_files()}
    assert {'rotations.py', 'cdr_jit.py', 'controller.py', 'estimator.py'} <= names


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
