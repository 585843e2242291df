"""ROS 2 nodes (extra ``[ros]``): the live navigator ``continuum_nav`` and a simulated robot.

``continuum-nav ros navigator [SCENARIO|FILE] [--ros-args ...]`` and
``continuum-nav ros sim [SCENARIO|FILE] [--rate R] [--duration S] [--metrics-out FILE]``.

Modules: :mod:`.env` (the environment the pip-installed ROS 2 needs), :mod:`.messages`
(message <-> numpy), :mod:`.params` (ROS parameters as scenario overrides), :mod:`.tracking`
(sphere velocities by marker id), :mod:`.navigator_node`, :mod:`.services` (its services and
run-time parameters), :mod:`.ratelog` (rate-limited logging), :mod:`.dds` (the localhost-only
Fast DDS profile), :mod:`.world` (plant, sensors, obstacles and goals of the simulated robot),
:mod:`.sim_node`, :mod:`.lifecycle` (the navigator as a managed node), :mod:`.realtime`
(SCHED_FIFO and CPU pinning, ``--realtime``/``--cpu``), :mod:`.cli`.
Only :mod:`.env`, :mod:`.params`, :mod:`.dds`, :mod:`.ratelog`, :mod:`.world`, :mod:`.realtime` and :mod:`.tracking` import without rclpy.
"""
