"""The real robot: the UR5e over RTDE, the Rochu gripper over Modbus-RTU, the D415 camera.

Installed as ``desk_tamp.hardware``. Nothing here imports pybullet, and no module imports
a driver (``ur_rtde``, ``pymodbus``, ``pyrealsense2``) when it is imported: each driver is
imported where a connection is opened, so planning and dry runs need none of them
(install them with the ``hardware`` extra).

- :mod:`~desk_tamp.hardware.servo`: the 500 Hz servo loop (timing, monitoring, stop)
  behind the core ``Executor`` seam, talking to a ``RobotLink`` and a ``GripperLink``;
- :mod:`~desk_tamp.hardware.rtde_link`: ``RobotLink`` over ur-rtde;
- :mod:`~desk_tamp.hardware.gripper`: the Rochu controller's Modbus-RTU coil protocol;
- :mod:`~desk_tamp.hardware.realsense`: one aligned colour + depth frame into a snapshot;
- :mod:`~desk_tamp.hardware.urscript`: the dry run's URScript program, and its parser.
"""
