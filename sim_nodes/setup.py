from setuptools import setup

package_name = 'sim_nodes'

setup(
    name=package_name,
    version='0.1.0',
    packages=['sim_nodes', 'sim_nodes.models'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hmr developers',
    maintainer_email='hmr@example.invalid',
    description='Simulator nodes: the HTV-cargo plant and the sensors, with their pure models',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = sim_nodes.plant_node:main',
            'sensors_node = sim_nodes.sensors_node:main',
        ],
    },
)
