"""Package set-up for trt_sim (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'trt_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/ament_index/resource_index/trt_jit_packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob(package_name + '/config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    package_data={package_name: ['config/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRT developers',
    maintainer_email='maintainers@trt-project.org',
    description=(
        'Nonlinear Newton-Euler model of the Tilt Rotor Tricopter, actuator and sensor '
        'models, trim, linearisation and the plant node.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'plant = trt_sim.entry:plant',
        ],
    },
)
