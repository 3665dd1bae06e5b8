"""Package set-up for trt_bridge (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'trt_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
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
        'MAVLink 2 serial bridge to the ATmega2560 flight controller and '
        'hardware-in-the-loop rig.'
    ),
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'bridge = trt_bridge.entry:bridge',
        ],
    },
)
