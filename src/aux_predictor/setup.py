"""Build script of the aux_predictor ament_python package."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'aux_predictor'

# One console script per executable; `ros2 run aux_predictor <name>` finds them under lib/aux_predictor.
CONSOLE_SCRIPTS = [
    'evaluate_predictor = aux_predictor.evaluate_cli:main',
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
