"""Build script of the aux_bringup ament_python package."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'aux_bringup'

# One console script per executable; `ros2 run aux_bringup <name>` finds them under lib/aux_bringup.
CONSOLE_SCRIPTS = [
    'play = aux_bringup.play_node:main',
    'record = aux_bringup.record_node:main',
    'run_graph = aux_bringup.graph:main',
    'report = aux_bringup.report:main',
    'run_route = aux_bringup.run_route:main',
    'fit_control_model = aux_bringup.fit_control_model_cli:main',
    'study = aux_bringup.study:main',
    'sensitivity = aux_bringup.sensitivity:main',
]

setup(
    name=PACKAGE,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='aux-stack maintainers',
    maintainer_email='maintainers@users.noreply.auxstack.example',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
