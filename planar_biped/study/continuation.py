"""Continuation in speed: the chains through a sweep's speeds, and their solves on an executor.

Each gait is continued along chains that reach every speed from both sides
(:func:`continuation_chains`); every solve is warm-started from its chain's previous converged
one. :class:`Continuations` submits each chain's next solve as soon as its previous one is in,
so the chains run side by side on the :class:`~planar_biped.study.executor.Executor`'s
workers, and merges a point's solves (one per chain through it, and its random starts) when
the last one is in (:func:`~planar_biped.study.executor.merge_starts`: the cheapest converged
gait, whichever finished first).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

from planar_biped.gait import Gait
from planar_biped.study.executor import Executor, Task, merge_starts, run_task


@dataclasses.dataclass
class Chain:
    """A continuation in speed: each speed warm-started from the chain's previous solve.

    ``speeds`` [m/s] are those left, in order; ``warm`` its last converged gait (file
    contents; None: the first speed is solved from the default guess, or, with ``after`` set,
    from the first solve of chain ``after``: the seed's)."""

    speeds: list[float]
    warm: dict | None = None
    after: int | None = None


def continuation_chains(speeds: list[float]) -> list[Chain]:
    """Two continuations through every speed, one from each side (the seed: three).

    Outward from the seed (the speed nearest the middle of the range, solved from the default
    guess) up to the fastest and down to the slowest; inward from each end of the range
    (solved there from the default guess) to the seed. A chain can settle in a local optimum
    that a chain coming from the other side does not (running at 2.3 m/s reached from below
    is 0.10 % dearer than from above, walking at 2.5 m/s 0.23 %), and the cheaper of the two
    is kept. The outward chain down (chain 1) starts from the seed's solve of chain 0."""
    middle = 0.5 * (speeds[0] + speeds[-1])
    seed = speeds.index(min(speeds, key=lambda v: (abs(v - middle), v)))
    below, above = speeds[:seed], speeds[seed + 1 :]
    chains = [Chain(speeds[seed : seed + 1] + above)]
    if below:
        chains += [Chain(below[::-1], after=0), Chain([*below, speeds[seed]])]
    if above:
        chains.append(Chain([*above[::-1], speeds[seed]]))
    return chains


class Continuations:
    """The solves of a sweep's points along the continuation chains of each gait.

    ``template`` is the task of every point but its gait, speed and warm start (its
    ``also_cold`` and ``starts`` are the sweep's); ``done`` the converged gaits by (gait,
    speed), the reused ones among them solved by no chain (they only warm the next speed).
    A point's slots: its chains' solves in chain order, then its random starts (the order of
    the merge, whichever finishes first).
    """

    def __init__(
        self,
        executor: Executor,
        template: Task,
        gaits: list[str],
        speeds: list[float],
        done: dict[tuple[str, float], Gait],
    ) -> None:
        self.executor, self.template, self.done = executor, template, done
        self.chains = {g: continuation_chains(speeds) for g in gaits}
        # future -> (gait, speed, chain or None for a random start, slot)
        self.pending: dict[Any, tuple[str, float, int | None, int]] = {}
        self.parts: dict[tuple[str, float], dict[int, dict]] = {}  # a point's results by slot
        self.through = {
            g: {v: [i for i, c in enumerate(self.chains[g]) if v in c.speeds] for v in speeds}
            for g in gaits
        }

    def task(self, gait: str, speed: float, warm: dict | None = None) -> Task:
        """The task of a point (warm-started from ``warm``, a gait file's contents)."""
        return dataclasses.replace(self.template, gait=gait, speed=speed, warm=warm)

    def _solves(self, gait: str, speed: float) -> int:
        """How many solves a point takes: one per chain through it, and its random starts."""
        return len(self.through[gait][speed]) + self.template.starts - 1

    def advance(self, g: str, i: int) -> None:
        """Chain i of gait g submits its next speed, passing over the finished points (their
        gait warms the next speed); a point's random starts go with its first solve."""
        chain = self.chains[g][i]
        while chain.speeds:
            v = chain.speeds.pop(0)
            slot = self.through[g][v].index(i)
            if (g, v) in self.done and (g, v) not in self.parts:  # reused: no solve
                chain.warm = self.done[(g, v)].to_dict()
                self._start_followers(g, i)
                continue
            task = self.task(g, v, chain.warm)
            # the default guess gives the same solve at every slot: with --cold-starts once
            also_cold = self.template.also_cold and slot == 0
            part = dataclasses.replace(task.part(0), also_cold=also_cold)
            self.pending[self.executor.submit(run_task, part)] = (g, v, i, slot)
            if (g, v) not in self.parts:
                self.parts[(g, v)] = {}
                for k in range(1, self.template.starts):
                    future = self.executor.submit(run_task, task.part(k))
                    self.pending[future] = (g, v, None, len(self.through[g][v]) + k - 1)
            return

    def _start_followers(self, g: str, i: int) -> None:
        """The chains that start from chain i's first solve, once it is in."""
        for j, follower in enumerate(self.chains[g]):
            if follower.after == i:
                follower.after, follower.warm = None, self.chains[g][i].warm
                self.advance(g, j)

    def solved(self, check: Callable[[], None]) -> Iterator[tuple[Task, dict]]:
        """Run every chain; yield (task, merged result) of each point as its last solve is
        in. ``check`` is called after every solve (it raises to stop the sweep)."""
        for g, chains in self.chains.items():
            for i, chain in enumerate(chains):
                if chain.after is None:
                    self.advance(g, i)
        while self.pending:
            for future in self.executor.wait_any(list(self.pending)):
                g, v, i, slot = self.pending.pop(future)
                self.parts[(g, v)][slot] = future.result()
                if i is not None:
                    start = self.parts[(g, v)][slot].get("start") or {}
                    gait = start.get("gait")
                    if gait is not None and gait.get("converged"):
                        self.chains[g][i].warm = gait
                    self._start_followers(g, i)
                    self.advance(g, i)
                solves = self._solves(g, v)
                if len(self.parts[(g, v)]) == solves:
                    solved = self.parts.pop((g, v))
                    task = self.task(g, v)
                    yield task, merge_starts(task, [solved[k] for k in range(solves)])
                check()  # an interrupt that C code swallowed during the task
