from setuptools import setup

package_name = 'control_nodes'

setup(
    name=package_name,
    version='0.1.0',
    packages=['control_nodes', 'control_nodes.core'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hmr developers',
    maintainer_email='hmr@example.invalid',
    description='Control nodes: Kalman estimator, PID tension allocator after Lee, actuator controllers, valves, clamp '
    'valves, clamp, line tension and standard supervisors, tension demand',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'estimator_node = control_nodes.estimator_node:main',
            'allocator_node = control_nodes.allocator_node:main',
            'actuator_node = control_nodes.actuator_node:main',
            'valve_node = control_nodes.valve_node:main',
            'clamp_valve_node = control_nodes.clamp_valve_node:main',
            'supervisor_node = control_nodes.supervisor_node:main',
            'system_supervisor_node = control_nodes.system_supervisor_node:main',
            'standard_supervisor_node = control_nodes.standard_supervisor_node:main',
            'demand_node = control_nodes.demand_node:main',
        ],
    },
)
