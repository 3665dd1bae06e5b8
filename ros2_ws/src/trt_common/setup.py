"""Package set-up for trt_common (ament_python)."""
from setuptools import find_packages, setup

package_name = 'trt_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/ament_index/resource_index/trt_jit_packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRT developers',
    maintainer_email='maintainers@trt-project.org',
    description=(
        'Middleware shared by the TRT packages: CDR codec and numba message kernels, node '
        'parameters and QoS, executors and the start gate, the intra-process bus, the jit cache.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
)
