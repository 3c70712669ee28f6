"""ObjectGoal evaluation: success, SPL (Anderson et al. 2018), 90% bootstrap intervals, metrics.json.

`evaluate(agent_factory, episodes, world_factory, workers, out_dir)` is the entry point; the CLI
`python -m vlv.evaluate run_dir=... [nav=... stop=...]` re-evaluates a trained run.
"""

from vlv.evaluate.runner import HouseWorlds, evaluate

__all__ = ["HouseWorlds", "evaluate"]
