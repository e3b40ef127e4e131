"""The CM-530 program generator: C sources, Makefile and README for the robot's controller.

- ``gait_program``: one gait as a C program (Robotis Embedded C API), optionally with the
  on-board balance law; its sources and templates are the package data ``gait_project/``.
- ``steer_program``: a steering set driven by the RC-100 remote; its own sources are in
  ``steer_project/``, and it reuses the gait project's board files.

The C files are found with ``importlib.resources`` (package data of ``evogait.cm530``).

May import: ``evogait.transfer`` (calibration, playback table, errors), ``balance``,
``steer`` (the gait set, for ``steer_program``), ``sim`` (gyro constants, control
period), ``robot``, ``gait``, ``units``, ``atomic``, ``outputs``. Never ``live``,
``motionfile`` or ``cli``.
"""
