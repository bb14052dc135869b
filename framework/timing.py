"""Wall-clock accounting of where a run spends its time (for benchmarks and the summary).

Sections used by the engine: ``neighbours``, ``contacts`` (create/break, friction
law), ``model:<name>`` (each model's contribution: pair kernels, blocks, forcing),
``pattern`` (sparse pattern and symbolic analysis, once per candidate list),
``assembly``, ``factorization``, ``solve``, ``stress`` (induced stresses, shear
rate), ``integrate`` (moving particles, stretch update), ``step_rule`` (the relative
rule's per-pair bounds), ``observers``.
"""

from __future__ import annotations

from collections import defaultdict


class Timers:
    """Accumulated seconds per named section.

    Examples
    --------
    >>> from time import perf_counter
    >>> timers = Timers()
    >>> start = perf_counter()
    >>> timers.add("neighbours", perf_counter() - start)
    >>> list(timers.seconds)
    ['neighbours']
    >>> timers.reset()
    >>> dict(timers.seconds)
    {}
    """

    def __init__(self) -> None:
        self.seconds: defaultdict[str, float] = defaultdict(float)

    def add(self, section: str, seconds: float) -> None:
        """Add ``seconds`` [s] to ``section``."""
        self.seconds[section] += seconds

    def reset(self) -> None:
        """Forget everything measured so far."""
        self.seconds.clear()

    def table(self, steps: int) -> list[tuple[str, float, float]]:
        """Rows (section, ms per step, share of the total), largest first."""
        total = sum(self.seconds.values()) or 1.0
        rows = [(k, 1e3 * v / max(steps, 1), v / total) for k, v in self.seconds.items()]
        return sorted(rows, key=lambda row: -row[1])
