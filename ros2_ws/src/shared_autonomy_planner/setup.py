from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'shared_autonomy_planner'


def tree(directory) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under ``directory`` (of this package)."""
    entries = {}
    for path in sorted(glob(os.path.join(directory, '**', '*'), recursive=True)):
        if os.path.isfile(path):
            entries.setdefault(os.path.join('share', PACKAGE, os.path.dirname(path)),
                               []).append(path)
    return list(entries.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        # Listed as a colcon hook in colcon.meta: puts sa-plan and sa-experiment on PATH.
        ('share/' + PACKAGE + '/hook', ['hook/cli_path.dsv']),
        # The CLIs in <prefix>/bin too: colcon puts that on PATH in any workspace.
        ('bin', sorted(glob('bin/*'))),
        # Parameter files, settings, the robot file and the scenarios (the repository's
        # config/ links to them), and the shipped joystick sessions (data/sessions/).
        *tree('config'),
        *tree('data'),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='Shared autonomy TO maintainers',
    maintainer_email='maintainers@shared-autonomy-to.invalid',
    description=open('package.xml').read().split('<description>')[1].split('</description>')[0],
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sa-plan = shared_autonomy_planner.cli.plan:main',
            'sa-experiment = shared_autonomy_planner.cli.experiment:main',
            'sa-nav-viewer = shared_autonomy_planner.viewers.nav_viewer:main',
            'heuristic_model = shared_autonomy_planner.nodes.heuristic_model_node:main',
            'planner = shared_autonomy_planner.nodes.planner_node:main',
            'scene_viewer = shared_autonomy_planner.nodes.scene_viewer_node:main',
        ],
    },
)
