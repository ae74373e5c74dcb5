"""The simulated teaching world (paper §5.2), in pybullet.

- :mod:`.skills`: the list of skills every layer reads;
- :mod:`.world`: ``TeachingWorld``, the gravity-compensated arm, tool, goal
  object and beans stepped together;
- :mod:`.world_config`: its validated configuration; :mod:`.world_state`: a
  snapshot of it (and the packed layout the recording uses);
- :mod:`.assets`: the robot's URDF with the spoon or block holder;
- :mod:`.objects`: bowl, cup, target area, block; :mod:`.beans`: coffee
  beans; :mod:`.bean_counting`: beans inside a region (grams);
  :mod:`.resting_beans`: resting beans far from the tool made static;
- :mod:`.hand`: the teacher's virtual hand (a spring-damper on the tool
  frame); :mod:`.hand_path`: timed hand waypoints to per-step targets;
- :mod:`.poses`: rigid-body pose helpers; :mod:`.urdf_kinematics`: link
  transforms from joint positions, in batches;
- :mod:`.inverse_kinematics`: the one limit-aware inverse kinematics (the
  world's start pose, every replayed sample).
"""
