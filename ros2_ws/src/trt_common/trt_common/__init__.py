"""Middleware shared by the TRT packages: CDR codec, node parameters, QoS, executors, jit cache.

Nothing here knows the vehicle: the simulator, the controller, the bridge and the bring-up
build on these modules, and they import none of those packages.
"""

__version__ = '0.1.0'
