"""TODIRL on the product MDP (torch), the two baselines, and exact task performance."""

__all__: list[str] = []
