"""TODIRL on the product MDP (torch), the two baselines, and exact task performance."""

from irl.bc import BehaviourCloning
from irl.demos import Demonstrations, sample_demonstrations
from irl.evaluation import task_performance
from irl.solvers import hard_value_iteration, soft_value_iteration
from irl.todirl import TODIRL, MaxEntIRL, TrainingHistory

__all__: list[str] = []
__all__ += ["hard_value_iteration", "soft_value_iteration"]
__all__ += ["Demonstrations", "sample_demonstrations", "task_performance"]
__all__ += ["TODIRL", "MaxEntIRL", "TrainingHistory"]
__all__ += ["BehaviourCloning"]
