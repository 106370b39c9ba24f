"""Union-find over index pairs, shared by lowering (seam vertices) and the stitch checks (panel corners)."""
from __future__ import annotations

import numpy as np


def components(n: int, pairs: np.ndarray) -> np.ndarray:
    """Union-find over vertex pairs: each vertex's representative, the smallest index of its set
    (so chains through several stitches at a shared corner end in one vertex)."""
    root = list(range(n))

    def find(i):
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for i, j in pairs.tolist():
        ri, rj = find(i), find(j)
        if ri != rj:
            root[max(ri, rj)] = min(ri, rj)
    rep = np.arange(n, dtype=np.int64)
    sewn = np.unique(pairs)
    rep[sewn] = [find(i) for i in sewn.tolist()]
    return rep
