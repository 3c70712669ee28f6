"""The branching experiment (paper: "Is action pseudo-labeling necessary?"): `world` (the small grid world
and its rendered egocentric views), `experiment` (videos, labels, training and rollouts; `run_branching`,
the pipeline's `branching` stage), `plots` (value maps and rollouts). `python -m vlv.studies.branching`
runs dqn, td0 and mc side by side (`experiment.main`)."""
