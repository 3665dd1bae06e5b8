"""The jit cache across packages: every graph kernel is stamped with every registered package.

Packages register in the ament index (``trt_jit_packages``, see ``trt_common.jit``); these tests
need the built workspace (``scripts/env.sh``), as the graph does.
"""

from trt_common import jit


def test_the_graph_packages_are_registered():
    """trt_common, trt_sim and trt_control put their files into the stamp."""
    assert {'trt_common', 'trt_sim', 'trt_control'} <= set(jit.registered_packages())


def test_every_kernel_uses_the_package_locator():
    """Kernels of both packages (and ones that call across files) cache with the package stamp."""
    from trt_common import cdr_jit
    from trt_control import conversions as ccv
    from trt_control.controller import active_kernel
    from trt_control.estimator import filter_kernel, step_kernel
    from trt_sim import conversions, integrator, plant, rotations, sensors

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
