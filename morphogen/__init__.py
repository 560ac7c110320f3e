"""morphogen: agent-based morphogenesis (MapDevo3D and beyond).

Public API::

    genome = morphogen.load_genome("genomes/blob.yaml")
    embryo = morphogen.develop(genome, seed=1)
    result = morphogen.behave(embryo, "floor", seconds=10)   # the physical phase
    trial = morphogen.trial(genome, seed=1, scene="floor", seconds=10)  # both, no files
    result = morphogen.run(morphogen.RunRequest("blob", out=Path("out/blob")))  # the CLI
    morphogen.show(embryo)                 # in a notebook: Rerun's viewer (extra notebook)
"""

from morphogen.behaviour import Behaviour, Column, DivisionPlan
from morphogen.errors import GenomeError, MorphogenError, PluginError, SimulationError
from morphogen.hookspecs import hookimpl
from morphogen.lazy import lazy_exports

__version__ = "0.1.0"

__all__ = [
    "Behaviour",
    "Column",
    "DivisionPlan",
    "Embryo",
    "GenomeError",
    "MorphogenError",
    "PluginError",
    "RunRequest",
    "RunResult",
    "Simulation",
    "SimulationError",
    "__version__",
    "behave",
    "compile_body",
    "develop",
    "genome_path",
    "hookimpl",
    "load_genome",
    "run",
    "show",
    "trial",
]


# The heavier modules import lazily, so that `import morphogen` stays cheap and plugins
# can `from morphogen import hookimpl` without a cycle.
__getattr__ = lazy_exports(__name__, {
    "develop": "morphogen.scheduler",
    "genome_path": "morphogen.shipped",
    "Simulation": "morphogen.scheduler",
    "load_genome": "morphogen.genome",
    "behave": "morphogen.physics.embryo_run",
    "compile_body": "morphogen.physics.compile",
    "Embryo": "morphogen.embryo",
    "show": "morphogen.record.notebook",
    "run": "morphogen.pipeline",
    "RunRequest": "morphogen.pipeline",
    "RunResult": "morphogen.pipeline",
    "trial": "morphogen.pipeline",
})
