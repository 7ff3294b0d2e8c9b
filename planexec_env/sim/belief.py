"""The agent's belief rho(p) per proposition, from observations (paper 000, Phase 2).

Propositions without a sensing rule are observed all the time (rho is 0 or 1). A fact with a
rule is observed while one of its witnesses holds (``machine_on ?m`` while a robot is at
``?m``); between observations its belief ages from the last observed value towards the
rule's prior: ``rho = prior + (last - prior) * 0.5 ** (elapsed / half_life)``. The agent's
own action effects on a fact count as an observation of it.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from ..kernels import csr, observe_beliefs, pack
from ..task.model import Task
from .ground import GroundModel


def bits_to_array(bits: int, n: int) -> np.ndarray:
    """A Python-int bitset as a float64 0/1 array of length ``n``."""
    raw = np.frombuffer(bits.to_bytes((n + 7) // 8 or 1, "little"), dtype=np.uint8)
    return np.unpackbits(raw, bitorder="little")[:n].astype(np.float64)


class Belief:
    """rho per proposition, updated from the ground truth through the sensing model."""

    def __init__(self, task: Task, model: GroundModel, props: int, time: float = 0.0):
        self.task, self.model = task, model
        n = task.num_props
        # rows: rho followed by two constants, 1 and 0 (padding for the executor's condition
        # tables); the last observed value; its time. ``padded`` and ``rho`` are views of
        # row 0, updated in place.
        self._state = np.zeros((3, n + 2))
        self._state[0, :n] = bits_to_array(props, n)
        self._state[0, n] = 1.0
        self._state[1, :n] = self._state[0, :n]
        self._state[2] = time
        self.padded = self._state[0]
        self.rho = self.padded[:n]
        rules = model.sensing
        self._tables = pack([
            [i for i in range(n) if not model.sensed_bits >> i & 1],
            [r.prop for r in rules], *csr([[i for i in range(n) if r.witnesses >> i & 1]
                                           for r in rules])])
        self._rates = np.array([[r.prior for r in rules], [r.half_life for r in rules]],
                               dtype=np.float64).reshape(2, len(rules))
        self._bytes = (n + 7) // 8 or 1
        self.time = time

    def observe(self, props: int, time: float, touched: int = 0) -> None:
        """Updates rho at ``time`` from the true ``props``; ``touched`` are facts the agent's
        own actions just changed (known)."""
        size = self._bytes
        observe_beliefs(self._state, self._tables, self._rates,
                        props.to_bytes(size, "little") + touched.to_bytes(size, "little"),
                        size, float(time))
        self.time = time

    def snapshot(self) -> Tuple[np.ndarray, float]:
        """The belief's state (rho, the last observed values and their times), copied."""
        return self._state.copy(), self.time

    def restore(self, state: Tuple[np.ndarray, float]) -> None:
        """Puts the belief back in a :meth:`snapshot`'s state (copied in place: ``rho`` and
        ``padded`` stay views of it)."""
        self._state[...] = state[0]
        self.time = state[1]

    def draw_unobserved(self, rng: np.random.Generator, props: int) -> Tuple[int, int]:
        """A draw of the facts not observed in the true state ``props`` (a sensed fact none of
        whose witnesses holds), each true with probability rho: ``(the drawn true facts, the
        unobserved facts)`` as bitsets, for a simulated future that does not read the truth.
        One draw from ``rng`` per sensing rule, observed or not."""
        rules = self.model.sensing
        if not rules:
            return 0, 0
        draws = rng.random(len(rules))
        observed = 0
        for rule in rules:
            if props & rule.witnesses:
                observed |= 1 << rule.prop
        unobserved = self.model.sensed_bits & ~observed
        true = 0
        rho = self.rho
        for rule, u in zip(rules, draws):
            if unobserved >> rule.prop & 1 and u < rho[rule.prop]:
                true |= 1 << rule.prop
        return true, unobserved

    def believed_props(self) -> int:
        """The ``P`` part of the state: the propositions believed more likely true than not."""
        packed = np.packbits(self.rho >= 0.5, bitorder="little")
        return int.from_bytes(packed.tobytes(), "little")
