"""Build script of the aux_plant ament_python package."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'aux_plant'

# One console script per executable; `ros2 run aux_plant <name>` finds them under lib/aux_plant.
CONSOLE_SCRIPTS = [
    'calibrate = aux_plant.calibrate_cli:main',
    'fit_control_model = aux_plant.fit_control_model_cli:main',
    'audit = aux_plant.audit_cli:main',
    'make_road_bag = aux_plant.road_bag:main',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*', 'data/*/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='aux-stack developers',
    maintainer_email='aux-stack@example.org',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
