"""``xenoloop simulate``: run design files through the simulator (S3, S5.2).

Several design files in one call are simulated as one batch; one JSON object
per design is printed per line, in input order. A file that fails to load
prints an object with ``"error"`` and ``"stable": false`` and the rest are
still simulated; the exit status is then 1.

A scene file (``*.scene.json``, docs/scenes.md) is simulated on its own,
all its bodies and objects together (thesis S10); it prints one object per
body and per object (``id``, ``kind``, ``mass``, ``com_start``, ``com_end``,
``displacement``, ``stable``, ...; a debris lattice one per particle),
and ``--trajectory`` writes one file per scene holding every component.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from pipeline.design import DesignError, load_design
from pipeline.io import output_path
from pipeline.sim import load_environment, simulate


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate design files (batched) and print JSON results",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("designs", nargs="+", type=Path, help="*.design.json or *.scene.json files")
    p.add_argument("--env", default=None, help="land | water | ENV.yaml/json (default: the settings', else water)")
    from pipeline.settings import add_arguments
    add_arguments(p, "top-level environment")
    p.add_argument("--seconds", type=float, default=None, help="evaluation time (s)")
    p.add_argument("--settle", type=float, default=None, help="settle time (s)")
    p.add_argument("--trajectory", type=Path, default=None,
                   help="write t, com, pos to this .npz (one design; with several designs "
                        "a {id} placeholder or a directory is required)")
    p.add_argument("--trajectory-rate", type=float, default=50.0,
                   help="trajectory sample rate in Hz (default 50)")
    p.set_defaults(func=main)


def _traj_path(template: Path, design_id: str, n: int) -> Path:
    """Where one design's trajectory goes: ``template`` itself (one design,
    a ``.npz`` name), the template with ``{id}`` filled in, or
    ``template/{id}.trajectory.npz``; the id never leads out of the folder
    the user named (:func:`pipeline.io.output_path`)."""
    s = str(template)
    if "{id}" in s:
        folder = os.path.dirname(s[:s.index("{id}")])
        return output_path(folder or ".", s[len(folder):].lstrip("/").replace("{id}", design_id))
    if n == 1 and template.suffix == ".npz":
        return template
    return output_path(template, f"{design_id}.trajectory.npz")


def _scene_lines(path: Path, args: argparse.Namespace, env, n: int) -> tuple[list[dict], bool]:
    """Simulate one scene file; its output lines and whether it loaded."""
    from pipeline.sim.scene import SceneError, load_scene, save_scene_trajectory, simulate_scene
    try:
        scene = load_scene(path)
    except SceneError as exc:
        return [{"file": str(path), "stable": False, "error": str(exc)}], False
    rate = args.trajectory_rate if args.trajectory else None
    res = simulate_scene(scene, env, seconds=args.seconds, settle=args.settle, record=rate)
    lines = [{"file": str(path), "scene": scene.id, **r.to_dict()} for r in res]
    if args.trajectory:
        tp = _traj_path(args.trajectory, scene.id, n)
        save_scene_trajectory(tp, res)
        for line in lines:
            line["trajectory"] = str(tp)
    return lines, True


def main(args: argparse.Namespace) -> int:
    from pipeline.settings import environment_of
    from pipeline.sim.scene import is_scene_file

    env = load_environment(environment_of(args))
    designs, slots, errors = [], [], {}
    scenes: dict[int, list[dict]] = {}
    for i, path in enumerate(args.designs):
        if is_scene_file(path):
            scenes[i], ok = _scene_lines(path, args, env, len(args.designs))
            if not ok:
                errors[i] = scenes[i][0]["error"]
            continue
        try:
            designs.append(load_design(path))
            slots.append(i)
        except DesignError as exc:
            errors[i] = str(exc)
    rate = args.trajectory_rate if args.trajectory else None
    results = simulate(designs, env, seconds=args.seconds, settle=args.settle, record=rate) if designs else []
    by_slot = dict(zip(slots, results))
    for i, path in enumerate(args.designs):
        if i in scenes:
            for line in scenes[i]:
                print(json.dumps(line))
            continue
        if i in errors:
            print(json.dumps({"file": str(path), "stable": False, "error": errors[i]}))
            continue
        r = by_slot[i]
        out = {"file": str(path), **r.to_dict()}
        if args.trajectory and r.trajectory is not None:
            tp = _traj_path(args.trajectory, r.id, len(args.designs))
            r.trajectory.save(tp)
            out["trajectory"] = str(tp)
        print(json.dumps(out))
    sys.stdout.flush()
    return 1 if errors else 0
