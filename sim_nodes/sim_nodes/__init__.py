"""Simulator side of the hmr prototype: the plant and sensors nodes and their pure models."""
