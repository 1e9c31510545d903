"""Stand-ins for vendor libraries, built as module objects with the same names (tests, dry checks).

:func:`~hardware.drivers.standins.franky.make_franky` and
:func:`~hardware.drivers.standins.realsense.make_pyrealsense2` return a ``types.ModuleType`` that a driver
can be handed (``module=``) in place of the real library. They reproduce the API the drivers use, with
simple behaviour (a wrist that moves to its target at bounded speed; cameras that serve given images).
"""
