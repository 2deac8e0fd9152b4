"""Executing plans on a robot, simulated or real: the closed loop and its seams.

:mod:`~desk_tamp.execution.loop` is observe → plan → pre-flight → execute → check →
recover; it talks to an :class:`~desk_tamp.execution.executor.Executor` (pybullet in
``desk_tamp.sim``, the UR5e in ``desk_tamp.hardware``), an
:class:`~desk_tamp.execution.observer.Observer` (what the planner sees) and a
:class:`~desk_tamp.execution.observer.StateReader` (what the checks read), and never
knows whether the arm is simulated. :mod:`~desk_tamp.execution.judge` grounds observed
scenes to check actions and the goal; :mod:`~desk_tamp.execution.robot_link` is the
small interface a servo loop drives an arm through.
"""
