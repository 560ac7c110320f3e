"""The held-out protocol: which development seeds decide, and which only report.

Seeds come in blocks of 16. *train* (0-15) and *validate* (16-47) are where every
choice that changes a shipped genome is made; *test* (48-111, four blocks) is run
once for each candidate to ship and reports its result, never chooses. A result
tuned on the seeds it is reported on is not a result::

    split_seeds("validate")          # [16, 17, ..., 47]
    split_seeds("train+validate")    # [0, ..., 47]: what `morphogen evolve --split` scores on
    blocks("test")                   # four lists of 16 seeds
"""

from __future__ import annotations

from morphogen.errors import UsageError

BLOCK = 16
#: Each split's seeds, as a half-open range.
SPLITS: dict[str, range] = {"train": range(0, 16), "validate": range(16, 48),
                            "test": range(48, 112)}


def split_seeds(name: str) -> list[int]:
    """The seeds of a split, or of splits joined by ``+`` (``train+validate``), in order.

    Raises:
        UsageError: an unknown split name, or one named twice.
    """
    parts = name.split("+")
    unknown = [p for p in parts if p not in SPLITS]
    if unknown or len(set(parts)) != len(parts):
        raise UsageError(f"--split {name!r}: expected one of {', '.join(SPLITS)}, or "
                         "several joined by + (e.g. train+validate)")
    return sorted(s for p in parts for s in SPLITS[p])


def blocks(name: str) -> list[list[int]]:
    """The split's seeds in blocks of :data:`BLOCK` (test: four)."""
    seeds = split_seeds(name)
    return [seeds[i:i + BLOCK] for i in range(0, len(seeds), BLOCK)]


def split_of(seed: int) -> str:
    """The split a seed belongs to (``"beyond"`` past the test block)."""
    return next((name for name, r in SPLITS.items() if seed in r), "beyond")
