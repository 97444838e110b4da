from setuptools import setup

package_name = 'hmr_runtime'

setup(
    name=package_name,
    version='0.1.0',
    packages=['hmr_runtime'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hmr developers',
    maintainer_email='hmr@example.invalid',
    description='The hmr node runtime: base node, lean node loop, topic contract and QoS, lockstep protocol, DDS '
    'environment',
    license='Apache-2.0',
)
