"""The thesis S10 task environments (manipulation, transport, expulsion,
collective behaviour) as scenes built from designs (:mod:`pipeline.tasks.scenes`),
their scores (:mod:`pipeline.tasks.scores`) and a population's evaluation
(:mod:`pipeline.tasks.evaluate`); docs/tasks.md."""

#: the generator's goal behaviours (``generator.task``): locomotion (S5.2) and S10.1-S10.4
TASKS = ("locomotion", "manipulation", "transport", "expulsion", "aggregation")
#: tasks whose fitness is a scene's score during evolution; aggregation evolves for locomotion and
#: is scored in the collective scene afterwards (S10.4: "evaluated together at a later stage")
SCENE_TASKS = ("manipulation", "transport", "expulsion")
