"""morphogen: agent-based morphogenesis (MapDevo3D and beyond).

Public API::

    genome = morphogen.load_genome("genomes/blob.yaml")
    embryo = morphogen.develop(genome, seed=1)
    result = morphogen.behave(embryo, "floor", seconds=10)   # the physical phase
"""

from morphogen.behaviour import Behaviour, Column, DivisionPlan
from morphogen.errors import GenomeError, MorphogenError, PluginError, SimulationError
from morphogen.hookspecs import hookimpl

__version__ = "0.1.0"

__all__ = [
    "Behaviour",
    "Column",
    "DivisionPlan",
    "Embryo",
    "GenomeError",
    "MorphogenError",
    "PluginError",
    "Simulation",
    "SimulationError",
    "__version__",
    "behave",
    "develop",
    "hookimpl",
    "load_genome",
]


def __getattr__(name: str):
    # The heavier modules import lazily so that `import morphogen` stays cheap
    # and plugins can `from morphogen import hookimpl` without a cycle.
    if name in ("develop", "Simulation"):
        from morphogen import scheduler
        return getattr(scheduler, name)
    if name == "load_genome":
        from morphogen.genome import load_genome
        return load_genome
    if name == "behave":
        from morphogen.physics.embryo_run import behave
        return behave
    if name == "Embryo":
        from morphogen.embryo import Embryo
        return Embryo
    raise AttributeError(f"module 'morphogen' has no attribute {name!r}")
