"""The evaluation harness (paper §6.2): replay skills at held-out goal
locations, count beans, measure placement, run trials locally or on a Dask
cluster.

- :mod:`.session_plan`: which trials an evaluation of a session runs (§6.2.2);
- :mod:`.nominal_paths`: the teacher's intended path as a trajectory;
- :mod:`.inverse_kinematics`: tool-pose trajectories to joint targets;
- :mod:`.tracking_controller`: joint-space plans and the computed-torque
  controller that tracks them;
- :mod:`.trials`: one trial, executed in the world and measured;
- :mod:`.executors`: many trials in a local process pool or on Dask;
- :mod:`.report`: the metrics table (CSV, Parquet) and its Table 1 summary.
"""
