"""antmarch.envs: simulation, scenes and terrains, PettingZoo adapters and rendering."""

from antmarch.envs.scene import Scene, SceneError, builtin_scenes, load_scene

__all__ = ["Scene", "SceneError", "builtin_scenes", "load_scene"]
