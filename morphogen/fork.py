"""Grow a family of genomes that share a prefix: the prefix once, each genome from there.

Genomes that differ only in the parameters of modules that are founded during
development (a limb module triggered by the body's GRN) grow the same embryo,
bit for bit, until the first cell of such a module appears: before that step
no cell reads those parameters. :func:`develop_family` grows that shared
prefix once, captures the whole state the step before (the state a checkpoint
holds, :func:`morphogen.checkpoint.capture`), and grows every genome from it.
Each embryo is the one :func:`morphogen.develop` grows from one cell, bit for
bit (``tests/test_fork.py`` compares them over a grid of limb sizes).

What may differ between the genomes of a family (checked by
:func:`forkable_modules`): anything inside ``modules.<name>`` of a
module that is not the root module (the first, where development starts), except
its ``sa`` block: the self-assembly parameters of every module are read by
the mechanics of every step (the interaction cut-offs are the smallest over
all modules), before that module has a cell.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel

from morphogen.embryo import Embryo
from morphogen.errors import GenomeError
from morphogen.genome import load_genome


def _loaded(genomes: Sequence[Any]) -> list[Any]:
    """The genomes validated: loaded ones as they are, paths and mappings loaded."""
    return [g if isinstance(g, BaseModel) else load_genome(g) for g in genomes]


def forkable_modules(genomes: Sequence[Any]) -> tuple[str, ...]:
    """The modules in which loaded ``genomes`` differ, if they may share a prefix
    (the rule of the module docstring).

    Returns:
        The names of the modules (in genome order) whose parameters differ
        between the genomes; empty when they are all alike.

    Raises:
        GenomeError: the genomes differ outside the non-root modules' own
        parameters (their module lists, their root module, any module's
        ``sa``, or any other section), naming the first place.
    """
    whole = [g.model_dump(mode="json") for g in genomes]
    dumps = [{**{k: v for k, v in d.items() if k != "development"},
              **{k if k == "modules" else f"development.{k}": v
                 for k, v in d["development"].items()}} for d in whole]
    first = dumps[0]
    names = list(first["modules"])
    differ: set[str] = set()
    for k, other in enumerate(dumps[1:], start=1):
        if list(other["modules"]) != names:
            raise GenomeError(f"fork: genome {k} has other modules ({list(other['modules'])}) "
                              f"than genome 0 ({names})")
        for section in sorted(set(first) | set(other)):
            if section != "modules" and first.get(section) != other.get(section):
                raise GenomeError(f"fork: genome {k} differs from genome 0 in '{section}'; "
                                  "a family may differ only inside non-root modules")
        for index, name in enumerate(names):
            mine, theirs = first["modules"][name], other["modules"][name]
            if mine == theirs:
                continue
            if index == 0:
                raise GenomeError(f"fork: genome {k} differs in the root module '{name}', "
                                  "where development starts: there is no shared prefix")
            if mine.get("sa") != theirs.get("sa"):
                raise GenomeError(f"fork: genome {k} differs in development.modules.{name}.sa,"
                                  " which every step's mechanics reads: there is no shared "
                                  "prefix")
            differ.add(name)
    return tuple(n for n in names if n in differ)


#: A captured state: the arrays and the meta of :func:`morphogen.checkpoint.capture`.
Prefix = tuple[dict[str, np.ndarray], dict[str, Any]]


def shared_prefix(genomes: Sequence[Any], *, seed: int = 0) -> Prefix | None:
    """Grow the prefix the genomes share; the state the step before it ends.

    Args:
        genomes: genomes (loaded, paths or mappings; two or more), differing only as
            :func:`forkable_modules` allows.
        seed: the seed of every run.

    Returns:
        The state after the last step before the first cell of a module in
        which they differ appears (or before the step development stops in);
        None when that is the first step, so that nothing is shared.

    Raises:
        GenomeError: genomes that may not share a prefix. SimulationError:
        the prefix blew up (as each genome's run from one cell would).
    """
    from morphogen import checkpoint
    from morphogen.scheduler import Simulation

    genomes = _loaded(genomes)
    modules = forkable_modules(genomes)
    sim = Simulation(genomes[0], seed=seed)
    index = [sim.module_names.index(m) for m in modules]

    def founded() -> bool:
        return bool(np.isin(sim.state.column("module")[:sim.state.n], index).any())

    digest = checkpoint.genome_digest(sim.genome)
    sim.start()
    while not founded():
        state = checkpoint.capture(sim, digest=digest)
        if sim.step_once() or founded():
            # a run restored at step 0 would skip the on_start hooks: share nothing then
            return state if state[1]["step"] > 0 else None
    return None


def start_from(prefix: Prefix | None, sim: Any) -> Any:
    """Put a family's :func:`shared_prefix` into ``sim`` (a fresh
    :class:`~morphogen.scheduler.Simulation` of a genome of the family; nothing when
    ``prefix`` is None); ``sim``, to run on from there."""
    from morphogen import checkpoint

    if prefix is not None:
        checkpoint.apply(sim, *prefix, source="the family's shared prefix")
    return sim


def develop_from(prefix: Prefix | None, genome: Any, *, seed: int = 0) -> Embryo:
    """Grow ``genome`` from a family's :func:`shared_prefix` (from one cell if None):
    the embryo :func:`morphogen.develop` grows, bit for bit."""
    from morphogen.scheduler import Simulation

    return start_from(prefix, Simulation(genome, seed=seed)).run()


def develop_family(genomes: Sequence[Any], *, seed: int = 0) -> Iterator[Embryo]:
    """Grow every genome of a family from their shared prefix; yields the embryos in order.

    Args:
        genomes: genomes (loaded, paths or mappings), differing only as
            :func:`forkable_modules` allows.
        seed: the seed of every run.

    Yields:
        One :class:`Embryo` per genome, as :func:`morphogen.develop` would grow
        it (bit for bit), grown one at a time as they are taken.

    Raises:
        GenomeError: genomes that may not share a prefix.
    """
    genomes = _loaded(genomes)
    prefix = shared_prefix(genomes, seed=seed) if len(genomes) > 1 else None
    for genome in genomes:
        yield develop_from(prefix, genome, seed=seed)
