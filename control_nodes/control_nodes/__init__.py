"""Control side of the hmr prototype: estimator, tension allocator, actuator controllers, valves."""
