"""`python -m vlv.compare DIR...`: the paper's tables and plots from the runs under sweep folders."""
