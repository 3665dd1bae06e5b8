"""Package set-up for trt_bringup (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'trt_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob(package_name + '/config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/layouts', glob('layouts/*')),
        ('share/' + package_name + '/config/scenarios',
         glob(package_name + '/config/scenarios/*.yaml')),
    ],
    package_data={package_name: ['config/*.yaml', 'config/scenarios/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TRT developers',
    maintainer_email='maintainers@trt-project.org',
    description='Launch files, shared configuration and the trt command for the TRT stack.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'trt = trt_bringup.entry:trt',
            'pilot = trt_bringup.entry:pilot',
            'recorder = trt_bringup.entry:recorder',
            'state_publisher = trt_bringup.entry:state_publisher',
        ],
    },
)
