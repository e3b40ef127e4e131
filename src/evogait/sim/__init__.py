"""The simulator: gaits played on the MuJoCo Bioloid, recorded as ``Trajectory`` samples.

Holds the scenario of a rollout (``scenario``), its ``[simulation]`` table (``config``),
the AX-12 goal chain and moving-speed limit (``servo``), the GS-12 gyro (``gyro``), where
each sensor reading lies in ``sensordata`` and the ``Trajectory`` built from recorded rows
(``sensors``, ``trajectory``), and the two backends: ``rollout.Simulator`` (CPU,
``mujoco.rollout``) and ``warp_rollout.WarpSimulator`` (MuJoCo Warp).

May import: ``evogait.robot``, ``evogait.units``, ``evogait.section``,
``evogait.balance.law`` and itself (plus numpy, MuJoCo and Warp); never ``evolve``,
``evaluate``, ``envs`` or the command line, which build on it.
"""
