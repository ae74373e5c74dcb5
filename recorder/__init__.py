"""The teaching side (paper §3, §5.2), in four groups:

- :mod:`recorder.world`: the simulated world in pybullet (arm, tool, goal
  objects, beans, the teacher's hand, poses and link kinematics);
- :mod:`recorder.teacher`: the virtual teacher, its skill plans, the goal
  locations and the scripted sessions (``sessions/*.toml``) it plays;
- :mod:`recorder.daemon`: the teaching daemon, its control protocol, socket
  server, client and state machine;
- :mod:`recorder.files`: the recording files (MCAP writing, reading back,
  manifest, crash recovery, the session directory, software versions).
"""
