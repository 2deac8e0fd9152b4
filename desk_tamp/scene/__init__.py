"""Scene snapshots: the model, the JSON file format, built-in and random desks."""

from desk_tamp.scene.io import dumps, load, loads, save, scene_from_dict, scene_to_dict
from desk_tamp.scene.model import HOLDER, TABLE, Category, Kind, Scene, SceneObject, Size

__all__ = [
    "HOLDER",
    "TABLE",
    "Category",
    "Kind",
    "Scene",
    "SceneObject",
    "Size",
    "dumps",
    "load",
    "loads",
    "save",
    "scene_from_dict",
    "scene_to_dict",
]
