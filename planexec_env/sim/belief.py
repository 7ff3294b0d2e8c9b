"""The agent's belief rho(p) per proposition, from observations (paper 000, Phase 2).

Propositions without a sensing rule are observed all the time (rho is 0 or 1). A fact with a
rule is observed while one of its witnesses holds (``machine_on ?m`` while a robot is at
``?m``); between observations its belief ages from the last observed value towards the
rule's prior: ``rho = prior + (last - prior) * 0.5 ** (elapsed / half_life)``. The agent's
own action effects on a fact count as an observation of it.
"""

from __future__ import annotations

import numpy as np

from ..kernels import csr, observe_beliefs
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
        #: rho followed by two constants, 1 and 0: padding for the executor's condition
        #: tables (``rho`` is a view of the first ``n``, updated in place)
        self.padded = np.concatenate([bits_to_array(props, n), [1.0, 0.0]])
        self.rho = self.padded[:n]
        self._last_value = self.rho.copy()
        self._last_time = np.full(n, time)
        self._unsensed = np.array([i for i in range(n) if not model.sensed_bits >> i & 1],
                                  dtype=np.int64)
        rules = model.sensing
        self._sensed_prop = np.array([r.prop for r in rules], dtype=np.int64)
        self._witness_ptr, self._witness_idx = csr(
            [[i for i in range(n) if r.witnesses >> i & 1] for r in rules])
        self._prior = np.array([r.prior for r in rules], dtype=np.float64)
        self._half_life = np.array([r.half_life for r in rules], dtype=np.float64)
        self._bytes = (n + 7) // 8 or 1
        self._no_bytes = np.zeros(self._bytes, dtype=np.uint8)
        self.time = time

    def observe(self, props: int, time: float, touched: int = 0) -> None:
        """Updates rho at ``time`` from the true ``props``; ``touched`` are facts the agent's
        own actions just changed (known)."""
        observe_beliefs(self.rho, self._last_value, self._last_time, self._unsensed,
                        np.frombuffer(props.to_bytes(self._bytes, "little"), dtype=np.uint8),
                        np.frombuffer(touched.to_bytes(self._bytes, "little"), dtype=np.uint8)
                        if touched else self._no_bytes,
                        self._sensed_prop, self._witness_ptr, self._witness_idx, self._prior,
                        self._half_life, float(time))
        self.time = time

    def believed_props(self) -> int:
        """The ``P`` part of the state: the propositions believed more likely true than not."""
        packed = np.packbits(self.rho >= 0.5, bitorder="little")
        return int.from_bytes(packed.tobytes(), "little")
