"""The thesis S10 task environments (manipulation, transport, expulsion,
collective behaviour) as scenes built from designs; see :mod:`pipeline.tasks.scenes`."""
