"""ament_python package of the twin's model core, plant node, recorder and analysis."""

from setuptools import find_packages, setup

package_name = 'pneu_twin'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    package_data={package_name: ['presets/*.yaml', 'presets/noise/*.yaml', 'study/data/*.csv',
                                'study/data/*.yaml',
                                'view/*.json', 'dds/*.xml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='pneu-twin developers',
    maintainer_email='dev@pneu-twin.invalid',
    description='Digital twin of a two-cylinder servo-pneumatic manipulator.',
    license='Apache-2.0',
    entry_points={
        # Node executables (`ros2 run pneu_twin <name>`).  The `pneu` front door is
        # not listed here: it is a venv command written by the bootstrap (see
        # scripts/bootstrap.sh), so that `ros2 run` lists only nodes.
        'console_scripts': [
            'plant = pneu_twin.plant_node:main',
            'recorder = pneu_twin.recorder_node:main',
            'view = pneu_twin.view_node:main',
        ],
    },
)
