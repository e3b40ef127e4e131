"""What every path to the physical robot shares: calibration, playback table, errors.

- ``calibration``: simulated joint angles <-> robot ticks (sign/offset per ID), the
  per-joint limits, the speed cap, the calibration file.
- ``playback``: a gait sampled into robot ticks per step (``GaitPlan``, ``make_plan``) and
  the commands gate every goal row passes (``check_commands``, ``check_plan``), shared by
  the live bus (``evogait.live``), the motion file (``evogait.motionfile``) and the
  CM-530 program (``evogait.cm530``).
- ``errors``: ``HardwareError``, the base of every hardware-transfer error (the bus'
  errors are ``evogait.live.errors``, the motion file's ``evogait.motionfile.errors``),
  and the calibration and limit errors.

May import: ``evogait.errors``, ``atomic``, ``outputs``, ``userfile``, ``units``,
``robot``, ``gait``. Never ``live``, ``motionfile``, ``cm530``, ``steer`` or ``cli``: they
all build on this package.
"""
