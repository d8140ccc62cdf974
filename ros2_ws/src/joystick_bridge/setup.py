from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'joystick_bridge'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        # The nodes' parameter files; the repository's config/ links to them.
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
            'joy_bridge = joystick_bridge.nodes.joy_bridge:main',
            'joy_record = joystick_bridge.nodes.joy_record:main',
            'joy_replay = joystick_bridge.nodes.joy_replay:main',
            'key_joy = joystick_bridge.nodes.key_joy:main',
        ],
    },
)
