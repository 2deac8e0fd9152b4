"""Display colours (RGBA, 0..1) of the desk: one source for the simulator's visual shapes,
the plan picture and the rollout report."""

from __future__ import annotations

from types import MappingProxyType

from desk_tamp.scene.model import Kind

COLOUR_OF_KIND = MappingProxyType({
    Kind.PEN: (0.1, 0.2, 0.8, 1.0),
    Kind.ERASER: (0.95, 0.95, 0.9, 1.0),
    Kind.LEAD_CASE: (0.2, 0.2, 0.2, 1.0),
    Kind.RULER: (0.7, 0.85, 0.95, 0.8),
    Kind.TRIANGLE_RULER: (0.7, 0.95, 0.8, 0.8),
    Kind.BOOK: (0.6, 0.15, 0.1, 1.0),
    Kind.PAPER: (0.98, 0.98, 0.98, 1.0),
})
"""Colour of each kind of desk object."""
TABLE_RGBA = (0.75, 0.6, 0.45, 1.0)
"""The table top (a light wood)."""
HOLDER_RGBA = (0.3, 0.3, 0.35, 1.0)
"""The pen holder (dark grey plastic)."""
