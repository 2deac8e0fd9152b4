"""The one map between scene ids and PDDL object names.

PDDL is case-blind, so an object's PDDL name is its scene id in lower case; scene ids are
unique ignoring case (``desk_tamp.scene.io`` checks it), so the map is one to one.
"""

from __future__ import annotations

from desk_tamp.scene.model import Scene, SceneObject


def pddl_name(object_id: str) -> str:
    """The PDDL name of a scene id (PDDL is case-blind; ids are unique ignoring case)."""
    return object_id.lower()


def object_of(scene: Scene, name: str) -> SceneObject | None:
    """The object of ``scene`` that the PDDL name ``name`` names, or None (``table``, the
    holder, a counter, an unknown name)."""
    key = pddl_name(name)
    for obj in scene.objects:
        if pddl_name(obj.id) == key:
            return obj
    return None


def scene_id(scene: Scene, name: str) -> str:
    """The scene id that the PDDL name ``name`` names; a name no object has (``table``,
    the holder, a counter) is returned as it is."""
    obj = object_of(scene, name)
    return name if obj is None else obj.id
