from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'pusher_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/urdf', glob('urdf/*.urdf')),
        # The node's parameter file; the repository's config/ links to it.
        ('share/' + PACKAGE + '/config', sorted(glob('config/*.yaml'))),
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
            'nextage_sim = pusher_sim.nextage_sim_node:main',
        ],
    },
)
