"""Value learners (paper: "Value Learning via Off-policy Q-Learning" and its baselines).

`dqn` (Double DQN), `td0` and `mc` (policy evaluation), `strong` and `strong_vlv` (strong supervision),
`bc` (behaviour cloning, BCO(0)). `load_value_function` gives the navigation policy
f(I, c) = max_a Q(I, a, c). The branching experiment is `vlv.studies.branching`.
"""

from vlv.learn.value_fn import ValueFunction, load_value_function

__all__ = ["ValueFunction", "load_value_function"]
