"""Evaluating designs for an S10 task (docs/tasks.md): designs -> the task's
scene (:mod:`pipeline.tasks.scenes`) -> :func:`pipeline.sim.simulate_scene`
-> the task's score (:mod:`pipeline.tasks.scores`).

:class:`TaskSimulator` has the call shape of :func:`pipeline.sim.simulate`
(``designs, env, seconds=, settle=``) and returns one :class:`TaskResult`
per design whose ``displacement`` is the task's score, so the generator's
evaluator (``pipeline.evolve.run.Evaluator``) uses it unchanged in place of
the locomotion simulation.

Each design runs in its own scene: the components of a scene push each
other, so the compiled backend steps a scene one step at a time
(docs/scenes.md), and packing a population into one scene would make a
candidate's score depend on its neighbours' slots. A scene that goes
unstable, or that cannot be built, scores 0 with the reason in ``error``
and never stops the others.

S10.4 is not an evolution goal here: the thesis "individually evolved
designs can be evaluated together at a later stage in the pipeline. The
latter method was implemented: five of the fastest locomoting designs ...
were placed in the same environment amongst a grid of particulate matter".
So ``generator.task: aggregation`` evolves for locomotion and
:func:`collective_evaluation` scores the champions together afterwards
(``xenoloop collective``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from pipeline.design import Design
from pipeline.sim.scene import scene_from_dict, simulate_scene
from pipeline.tasks import SCENE_TASKS, TASKS
from pipeline.tasks.scenes import collective_scene, expulsion_scene, manipulation_scene, transport_scene
from pipeline.tasks.scores import OBJECT_ID, aggregation_of_results, scene_stable, task_score

log = logging.getLogger("xenoloop.tasks")

#: the thesis's evaluation time (s, after the 1 s settling of S5.2) of each task: S10.1 30 s ("instead
#: of 10 sec"), S10.2 10 s ("reverted back to 10 sec"); S10.3 and S10.4 give none, so the
#: locomotion's 10 s (S5.2). The configs under config/tasks/ set ``generator.seconds`` from these.
PAPER_SECONDS = {"locomotion": 10.0, "manipulation": 30.0, "transport": 10.0, "expulsion": 10.0,
                 "aggregation": 10.0}
#: thesis: the workspace of each task (S10.2: "a slightly larger, 10 x 10 x 9 workspace"; else S2's)
PAPER_LATTICE = {"transport": (10, 10, 9)}
#: thesis S10.4: "five of the fastest locomoting designs" in the collective scene
COLLECTIVE_DESIGNS = 5


def scored_task(task: str) -> str:
    """The task whose score a cycle's filters rank and re-simulate the
    champions by (thesis S7.1, S10): a scene task's own (S10.1-S10.3), so the
    design handed to the lab is the most robust at its task; locomotion for
    locomotion and for aggregation, whose designs evolve for locomotion and
    are scored together only afterwards (S10.4)."""
    if task not in TASKS:
        raise ValueError(f"task must be one of {list(TASKS)}, got {task!r}")
    return task if task in SCENE_TASKS else "locomotion"


def task_seconds(task: str, seconds: float | None = None) -> float:
    """An evaluation time for ``task``: ``seconds`` when set, else the
    thesis's (:data:`PAPER_SECONDS`)."""
    return PAPER_SECONDS[task] if seconds is None else float(seconds)


def simulator_for(task: str, record: float | None = None):
    """The simulation that scores designs by :func:`scored_task`:
    :func:`pipeline.sim.simulate` for locomotion, else a :class:`TaskSimulator`
    (the call shape of ``simulate``; results' ``displacement`` is the score)."""
    t = scored_task(task)
    if t == "locomotion":
        from pipeline.sim import simulate
        return simulate
    return TaskSimulator(t, record=record)


def task_scene(task: str, design: Design) -> dict:
    """The scene document of ``design`` for a scene task (S10.1-S10.3)."""
    if task == "manipulation":
        return manipulation_scene(design)
    if task == "transport":
        return transport_scene(design)
    if task == "expulsion":
        return expulsion_scene(design)
    raise ValueError(f"task_scene: task must be one of {list(SCENE_TASKS)}, got {task!r}")


@dataclass
class TaskResult:
    """One design's evaluation for a task. ``displacement`` is the task's
    score (named as a design's simulation result is, for the generator)."""

    id: str
    task: str
    displacement: float
    stable: bool
    error: str | None = None
    object_start: list[float] | None = None
    object_end: list[float] | None = None
    object_path: np.ndarray | None = None    # (T, 3) when recorded

    def to_dict(self) -> dict:
        return {"id": self.id, "task": self.task, "score": self.displacement, "stable": self.stable,
                "error": self.error, "object_start": self.object_start, "object_end": self.object_end}


@dataclass
class TaskSimulator:
    """Simulate designs in a task's scene; the call shape of
    :func:`pipeline.sim.simulate` (for ``Evaluator.simulate_fn``)."""

    task: str
    backend: str | None = None
    threads: int | None = None
    record: float | None = None            # frames per second recorded (object paths); None: none
    last_results: list = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if self.task not in SCENE_TASKS:
            raise ValueError(f"TaskSimulator: task must be one of {list(SCENE_TASKS)}, got {self.task!r}")

    def __call__(self, designs: Sequence[Design], env, seconds: float | None = None,
                 settle: float | None = None) -> list[TaskResult]:
        out = []
        self.last_results = []
        for d in designs:
            try:
                sc = scene_from_dict(task_scene(self.task, d))
                res = simulate_scene(sc, env, seconds=seconds, settle=settle, record=self.record,
                                     backend=self.backend, threads=self.threads)
            except (ValueError, ArithmeticError, RuntimeError) as exc:   # this design only
                log.warning("%s: %s scene failed: %s", d.id, self.task, exc)
                out.append(TaskResult(d.id, self.task, 0.0, False, f"{type(exc).__name__}: {exc}"))
                self.last_results.append(None)
                continue
            ok = scene_stable(res)
            obj = next(r for r in res if r.id == OBJECT_ID[self.task]).result
            errs = [f"{r.id}: {r.result.error or 'unstable'}" for r in res if not r.result.stable]
            path = None if obj.trajectory is None else np.asarray(obj.trajectory.com)
            out.append(TaskResult(d.id, self.task, task_score(self.task, res), ok,
                                  None if ok else "; ".join(errs) or "non-finite positions",
                                  [float(v) for v in obj.com_start], [float(v) for v in obj.com_end], path))
            self.last_results.append(res)
        return out


def evaluate_designs(task: str, designs: Sequence[Design], env, seconds: float | None = None,
                     settle: float | None = None, backend: str | None = None,
                     record: float | None = None) -> list[TaskResult]:
    """Each design's score for a scene task (S10.1-S10.3); ``seconds``
    defaults to the thesis's evaluation time of the task."""
    seconds = PAPER_SECONDS[task] if seconds is None else seconds
    return TaskSimulator(task, backend=backend, record=record)(designs, env, seconds=seconds, settle=settle)


def collective_designs(designs: Sequence[Design], n: int = COLLECTIVE_DESIGNS) -> list[Design]:
    """The ``n`` designs of the collective scene: the given designs (the
    fastest first) cycled until there are ``n`` (five copies of one
    champion when there is one)."""
    if not designs:
        raise ValueError("collective_designs: no designs")
    return [designs[i % len(designs)] for i in range(n)]


def collective_evaluation(designs: Sequence[Design], env, seconds: float | None = None,
                          settle: float | None = None, backend: str | None = None,
                          record: float | None = None, n: int = COLLECTIVE_DESIGNS) -> tuple[dict, dict, list]:
    """S10.4: the designs (:func:`collective_designs`) amid the 15x15 debris
    lattice, simulated together. Returns (scores, scene document,
    component results): ``scores`` has the aggregation measure
    (:func:`pipeline.tasks.scores.aggregation`), each body's planar
    displacement and ``stable``; an unstable scene scores 0."""
    seconds = PAPER_SECONDS["aggregation"] if seconds is None else seconds
    chosen = collective_designs(designs, n)
    doc = collective_scene(chosen)
    res = simulate_scene(scene_from_dict(doc), env, seconds=seconds, settle=settle, record=record,
                         backend=backend)
    ok = scene_stable(res)
    agg = aggregation_of_results(res, env.voxel_size)
    if not ok:
        agg["aggregation"] = 0.0
    scores = {"task": "aggregation", "seconds": seconds, "stable": ok, **agg,
              "designs": [d.id for d in chosen],
              "bodies": {r.id: float(r.result.displacement) for r in res if r.kind == "body"}}
    return scores, doc, res
