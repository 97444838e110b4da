"""Batch studies on the pure cores, in-process (no DDS): characteristics, free decays, sweeps."""
