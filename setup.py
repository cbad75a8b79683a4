"""ament_python package lfd_ros (colcon on a native Jazzy install, or pip into the project
venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'lfd_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['sim/models/*.xml', 'sim/robots/*.yaml', 'io/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.yaml')),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='lfd_ros developers',
    maintainer_email='lfd@example.org',
    description='Learning humanoid skills from teleoperated demonstrations (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'lfd = lfd_ros.cli:main',
            'lfd_monitor = lfd_ros.nodes.monitor:main',
            'sim_bridge = lfd_ros.nodes.sim_bridge:main',
            'teleop_demonstrator = lfd_ros.nodes.teleop_demonstrator:main',
            'recorder = lfd_ros.nodes.recorder:main',
            'feature_scorer = lfd_ros.nodes.feature_scorer:main',
            'segmenter = lfd_ros.nodes.segmenter:main',
            'skill_server = lfd_ros.nodes.skill_server:main',
            'lfd_teleop_device = lfd_ros.nodes.teleop_device:main',
            'lfd_container = lfd_ros.nodes.container:main',
        ],
    },
)
