"""The teaching side (paper §3, §5.2), in five groups:

- :mod:`recorder.world`: the simulated world in pybullet (arm, tool, goal
  objects, beans, the teacher's hand, poses and link kinematics);
- :mod:`recorder.teacher`: the virtual teacher, its skill plans, the goal
  locations and the scripted sessions (``sessions/*.toml``) it plays;
- :mod:`recorder.daemon`: the teaching daemon, its control protocol, socket
  server, client and state machine;
- :mod:`recorder.files`: the recording files (MCAP writing, reading back,
  manifest, crash recovery, the session directory, software versions);
- :mod:`recorder.datasets`: the recordings as the policy-learning tools'
  datasets (LeRobot v3.0, robomimic HDF5, rendered camera videos) and a
  LeRobot dataset read back into demonstrations.
"""
