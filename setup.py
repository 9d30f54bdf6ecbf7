"""ament_python package setup for flapping_ros.

``colcon build`` installs the executables into ``lib/flapping_ros`` (see setup.cfg) so that
``ros2 run flapping_ros sim`` finds them; ``pip install`` puts the same entry points, and the
``flapping-ros`` command, into the environment's ``bin/``.
"""
from glob import glob

from setuptools import find_packages, setup

package_name = 'flapping_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'benchmarks']),
    # PEP 561: the package ships its type hints (py.typed marker; not zip-safe for type checkers)
    package_data={package_name: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')
         + glob('config/*.json')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')
         + glob('launch/*.launch.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='flapping_ros developers',
    maintainer_email='flapping-ros@example.com',
    description='Live simulated heaving-plate flapping rig, MCAP recording and analysis.',
    license='Apache-2.0',
    python_requires='>=3.10',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'flapping-ros = flapping_ros.cli.main:main',
            'sim = flapping_ros.ros.sim_node:main',
            'record = flapping_ros.ros.record_node:main',
            'replay = flapping_ros.ros.replay_node:main',
            'analyze = flapping_ros.cli.analyze:main',
            'foxglove = flapping_ros.ros.foxglove_bridge:main',
        ],
    },
)
