"""Batched NumPy re-implementation of the Voxelyze soft-voxel model
(thesis S3, chapter 2; Hiller & Lipson 2014; docs/physics.md).

Public API::

    from pipeline.sim import load_environment, simulate
    results = simulate(designs, load_environment("water"))

``simulate`` takes many designs at once and returns one :class:`SimResult`
per design, in input order. Scenes (several bodies and free objects in one
environment, thesis S10; docs/scenes.md)::

    from pipeline.sim import load_scene, simulate_scene
    results = simulate_scene(load_scene("push.scene.json"), "water")
"""

from pipeline.sim.environment import (Drag, Environment, EnvironmentError_, LAND, PRESETS, WATER,
                                      load_environment, environment_from_dict)
from pipeline.sim.api import SimResult, Trajectory, simulate
from pipeline.sim.scene import Scene, SceneError, load_scene, simulate_scene

__all__ = ["Drag", "Environment", "EnvironmentError_", "LAND", "PRESETS", "WATER",
           "load_environment", "environment_from_dict", "SimResult", "Trajectory", "simulate",
           "Scene", "SceneError", "load_scene", "simulate_scene"]
