"""Manipulation primitives: one module per primitive, mapped from PDDL actions in ``registry``."""
