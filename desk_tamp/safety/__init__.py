"""Safety before motion: the workspace box and the pre-flight check of every trajectory.

:mod:`desk_tamp.safety.workspace` holds the box the TCP and every fingertip must stay in
(and its file format); :mod:`desk_tamp.safety.preflight` checks a timed trajectory,
sample by sample on the servo clock, before a single command is sent — to a simulated
arm or a real one.
"""
