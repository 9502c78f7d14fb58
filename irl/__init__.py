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
__all__ += ["infer_clauses"]
__all__ += ["RewardWrapper", "VectorRewardWrapper", "record"]

_LAZY = {"RewardWrapper": "irl.reward_wrapper", "VectorRewardWrapper": "irl.reward_wrapper"}
_LAZY["record"] = "irl.recording"
_LAZY["infer_clauses"] = "irl.infer"


def __getattr__(name: str) -> object:
    """The Gymnasium parts load on first use: ``import irl`` does not need the gym extra."""
    if name not in _LAZY:
        raise AttributeError(f"module 'irl' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name]), name)
