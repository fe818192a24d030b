"""The guiding task (paper, 3.2): pymunk world, ray-cast camera, OpenCV perception, primitives.

config (GuidingTask) -> world (pymunk) -> camera (image) -> perception (7 numbers);
primitives drive the guiding robot; env wraps it all as `mlrl/Guiding-v0`; render animates it.
"""
