"""`python -m vlv.studies.branching [hydra overrides]`: dqn, td0 and mc side by side (`experiment.main`)."""

from vlv.studies.branching.experiment import main

if __name__ == "__main__":
    main()
