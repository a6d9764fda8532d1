"""The plant model core: parameters, the jitted stepping kernel, the plant, simulations.

ROS-free: nothing here imports rclpy or knows about files beyond YAML presets.
"""
from . import jit_cache

jit_cache.refresh()   # before any kernel is imported (see jit_cache)
