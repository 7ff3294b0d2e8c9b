"""Helpers shared by the domain generators."""

from __future__ import annotations

from typing import List, Set, Tuple

import numpy as np


def pddl_number(x: float) -> str:
    """A number as the generators write it: an integer when it is one, else 3 decimals."""
    return str(int(x)) if float(x).is_integer() else f"{x:.3f}"


def connected_edges(rng: np.random.Generator, n: int, extra: int) -> List[Tuple[int, int]]:
    """Undirected edges ``(i, j)``, ``i < j``, over ``n`` nodes: a random spanning tree (so
    the graph is connected), then up to ``extra`` more random edges; in drawing order."""
    edges: List[Tuple[int, int]] = []
    seen: Set[Tuple[int, int]] = set()
    for k in range(1, n):
        i, j = sorted((k, int(rng.integers(0, k))))
        e = (i, j)
        edges.append(e)
        seen.add(e)
    for _ in range(extra):
        a, b = rng.choice(n, size=2, replace=False)
        i, j = sorted((int(a), int(b)))
        e = (i, j)
        if e not in seen:
            edges.append(e)
            seen.add(e)
    return edges
