"""The allocator setting for large graphs: set once, on glibc only, results unchanged."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from morphogen import heap, kernels

SCRIPT = """
import ctypes, numpy as np
from morphogen import heap, kernels
heap.MIN_LINKS = 10
x = np.random.default_rng(0).random((50, 3))
links = np.array([[i, j] for i in range(50) for j in range(i + 1, min(50, i + 4))])
before = heap._state
vec, r = kernels.link_vectors(x, links)
np.testing.assert_array_equal(r, np.linalg.norm(x[links[:, 1]] - x[links[:, 0]], axis=1))
print(before, heap._state, heap.keep_freed_memory())
"""


def test_a_large_graph_sets_the_allocator_once_and_measures_alike():
    assert kernels.available()
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         check=True).stdout.split()
    glibc = heap.glibc() is not None
    assert out == ["None", str(glibc), str(glibc)]


def test_small_graphs_leave_the_allocator_alone():
    out = subprocess.run([sys.executable, "-c", "import numpy as np\n"
                          "from morphogen import heap, kernels\n"
                          "x = np.random.default_rng(0).random((40, 3))\n"
                          "kernels.link_vectors(x, np.array([[0, 1], [1, 2]]))\n"
                          "print(heap._state)"], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["None"]
    assert heap.MIN_LINKS > 10 ** 6 and np.int64(heap.TOP_PAD_BYTES) > 0
