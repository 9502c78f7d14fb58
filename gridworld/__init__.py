"""The seed's temporal grid-world and the experiments that reproduce its Figs. 6 and 7."""

__all__: list[str] = []
