"""Function from structure from development: sweeps and searches over genomes, on Dask.

``import morphogen.search`` imports neither dask, cma nor matplotlib: each is
imported by the module that runs on it. Public names (imported on first use)::

    evaluate, evaluate_spec, EvalSpec          one evaluation, with or without Dask
    run_sweep, parse_vary, Vary                parametric sweeps (the paper's Fig. 6)
    run_evolve, find_genes, BodyPlan           CMA-ES + body-plan mutations
    DaskRunner                                 evaluations on a Dask cluster
    Task, Fitness, registry                    tasks and fitness functions (plugins)

Modules, one job each: ``paths`` (dotted genome paths, ``--vary``),
``evaluation``, ``tasks`` + ``hookspecs`` (the plugins), ``runner`` (Dask),
``table`` (results.csv, resume), ``progress``, ``run`` (the skeleton a sweep
and a search share: folder, table, progress, Dask), ``sweep``, ``plots``,
``genes`` (CMA-ES's parameters), ``bodyplan`` (mutation operators), ``evolve``
(propose, evaluate, tell).
"""

from __future__ import annotations

from morphogen.lazy import lazy_exports

_HOMES = {
    "evaluate": "morphogen.search.evaluation",
    "evaluate_spec": "morphogen.search.evaluation",
    "EvalSpec": "morphogen.search.evaluation",
    "run_sweep": "morphogen.search.sweep",
    "parse_vary": "morphogen.search.paths",
    "Vary": "morphogen.search.paths",
    "run_evolve": "morphogen.search.evolve",
    "find_genes": "morphogen.search.genes",
    "BodyPlan": "morphogen.search.bodyplan",
    "DaskRunner": "morphogen.search.runner",
    "Task": "morphogen.search.tasks",
    "Fitness": "morphogen.search.tasks",
    "registry": "morphogen.search.tasks",
}

__all__ = sorted(_HOMES)


__getattr__ = lazy_exports(__name__, _HOMES)
