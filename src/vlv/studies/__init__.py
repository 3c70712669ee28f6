"""Diagnostics and one-off studies of the method, apart from it: nothing below `vlv.studies` imports it.

- `probe`: the direction probe, whether a value function's best-scored view points toward a hidden target
  (`python -m vlv.studies.probe NAME=LEARNER_DIR ...`);
- `ceiling`: the probe's ceilings, value functions that see more than RGB (`python -m vlv.studies.ceiling`),
  with `ceiling_fit` (regressors fitted to the oracle's values) and `room_graph` (a room-graph prior);
- `reach`: what a tour store says about true rewards (`python -m vlv.studies.reach STORE`);
- `reward_report`: each reward rule's precision and recall (`python -m vlv.studies.reward_report LABELS`);
- `branching`: the branching experiment in its own small world (the pipeline's `branching` stage, and
  `python -m vlv.studies.branching`).

The benchmarks are `vlv.bench`, a layer of their own beside the pipeline.
"""
