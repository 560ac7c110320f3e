"""morphogen: agent-based morphogenesis (MapDevo3D and beyond).

Public API::

    genome = morphogen.load_genome("genomes/blob.yaml")
    embryo = morphogen.develop(genome, seed=1)
    result = morphogen.behave(embryo, "floor", seconds=10)   # the physical phase
    trial = morphogen.trial(genome, seed=1, scene="floor", seconds=10)  # both, no files
    result = morphogen.run(morphogen.RunRequest("blob", out=Path("out/blob")))  # the CLI
    morphogen.show(embryo)                 # in a notebook: Rerun's viewer (extra notebook)

    from morphogen import engine           # a run as a Model and a Data
    model = morphogen.compile_model(genome)
    data = morphogen.new_data(model, seed=1)
    engine.start(model, data)
    reason = engine.step(model, data)      # one step; '' while development goes on
"""

from morphogen.behaviour import Behaviour, Column, DivisionPlan
from morphogen.errors import GenomeError, MorphogenError, PluginError, SimulationError
from morphogen.hookspecs import hookimpl
from morphogen.lazy import lazy_exports

__version__ = "0.1.0"

__all__ = [
    "Behaviour",
    "Column",
    "Data",
    "DivisionPlan",
    "Embryo",
    "GenomeError",
    "Model",
    "MorphogenError",
    "PluginError",
    "RunRequest",
    "RunResult",
    "Simulation",
    "SimulationError",
    "__version__",
    "behave",
    "compile_body",
    "compile_model",
    "develop",
    "genome_path",
    "hookimpl",
    "load_genome",
    "new_data",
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
    "Model": "morphogen.model",
    "compile_model": "morphogen.model",
    "Data": "morphogen.data",
    "new_data": "morphogen.data",
})
