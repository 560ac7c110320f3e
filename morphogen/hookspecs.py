"""Every extension point of morphogen, grouped by stage.

The step protocol
=================
``develop()`` builds a plugin manager holding only the behaviours the genome
enables, places the initial cells, calls ``on_start`` once, then repeats one
*step* until a stop condition holds. A step walks these stages in this order;
each stage calls its hook once over the whole population (numpy arrays,
never one call per cell), and a stage whose hook no enabled plugin implements
is not called at all:

1. **neighbours** ``update_links``: refresh the link graph (Delaunay with
   cut-off d) when cells were born or moved more than the skin distance since
   the last rebuild; otherwise keep it.
2. **signals** ``compute_signals``: hop-counter gradients over the links.
3. **expression** ``express_genes``: gene regulatory network, module triggers.
4. **fields** ``compute_fields``: division field, stop signal, structural fields.
5. **division** ``plan_divisions`` then ``on_divided``: the core places the
   daughters and copies the columns their declarations say to inherit; when
   cells were born, ``update_links`` runs again (``ctx.born`` True) so that
   mechanics sees the newborn cells linked.
6. **mechanics** ``cell_forces`` (summed over plugins) drives the overdamped
   integrator γ dx/dt = ΣF (``numerics.method``, see :mod:`morphogen.integrate`;
   ``force_jacobian`` when the method needs it); then ``constrain_positions``
   (solid cores) runs on the new positions; ``potential_energy`` is called for
   diagnostics and the blow-up guard only.
7. **step end** ``on_step_end`` then ``should_stop``.

After each stage that ran, ``on_stage_end(ctx, stage)`` lets observers (the
Rerun recorder) see what that stage changed; it is outside the stage timers,
and when no enabled plugin implements it nothing is called.

After the last step ``on_finish`` receives the final ``Embryo``; cells cut out
between steps (an ablation) are announced by ``on_removed``.

Every stage hook receives one argument, ``ctx`` (a
:class:`morphogen.context.StageContext`): ``ctx.positions`` (N, dim) float64,
``ctx.links`` (E, 2) int64 with ``i < j``, ``ctx.genome``, ``ctx.step``,
``ctx.dt``, ``ctx.rng`` (the run's single ``numpy.random.Generator``),
``ctx.params`` (this plugin's validated genome parameters), ``ctx.module``
(N,) module index per cell, ``ctx.module_params`` (this plugin's parameters
per module index, None where not enabled) and ``ctx.column(name)`` for
per-cell columns. Arrays in ``ctx`` are views of the live state: a plugin
writes its own columns in place and returns what the hook asks for.

Lengths are in the genome's length unit (r_e = 1 in shipped genomes), time in
its time unit; forces are in units of k · length.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

if TYPE_CHECKING:
    import numpy as np

    from morphogen.behaviour import Behaviour, Column, DivisionPlan
    from morphogen.context import StageContext
    from morphogen.embryo import Embryo
    from morphogen.neighbors import LinkGraph

PROJECT = "morphogen"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)

#: The stages of one step, in order, with the hooks each one calls.
STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("neighbours", ("update_links",)),
    ("signals", ("compute_signals",)),
    ("expression", ("express_genes",)),
    ("fields", ("compute_fields",)),
    ("division", ("plan_divisions", "on_divided")),
    ("mechanics", ("cell_forces", "force_jacobian", "constrain_positions")),
    ("step_end", ("on_step_end", "should_stop")),
)


# --- declaration -----------------------------------------------------------

@hookspec
def declare_behaviour() -> Behaviour:  # type: ignore[empty-body]
    """Declare this plugin: name, genome parameters, per-cell columns.

    When: once, while the plugin registry is built (before any genome is
    validated), so that the genome schema can include the parameters.
    Returns: a :class:`morphogen.behaviour.Behaviour`. A plugin without this
    hook has no parameters and is enabled whenever it is passed to
    ``develop(plugins=[...])``.
    """


@hookspec
def genome_columns(genome: Any) -> list[Column] | None:
    """Declare per-cell columns that depend on the genome (e.g. one per gradient axis).

    When: once per run, when the simulation is set up, for enabled plugins.
    Gets: ``genome`` the validated genome.
    Returns: a list of :class:`morphogen.behaviour.Column`, or None. Names
    must not clash with other columns.
    """


@hookspec
def genome_cell_types(genome: Any) -> dict[str, list[str]] | None:
    """Declare the cell types a plugin assigns, per module.

    When: once per run, when the simulation is set up, for enabled plugins.
    Gets: ``genome`` the validated genome.
    Returns: module name -> type names (e.g. the GRN's identity genes), or
    None. ``Embryo.type_names`` lists, per module in genome order, the module
    name itself (cells of that module without an identity) then
    ``"<module>.<type>"`` for each declared type; ``ctx.type_index`` maps
    these names to ``cell_type`` values.
    """


@hookspec
def check_genome(genome: Any, allow_outside_paths: bool) -> list[str] | None:
    """Check what the schema cannot: references between parts of a genome.

    When: by ``load_genome``, after the genome validated against the schema,
    for every available plugin (enabled or not).
    Gets: ``genome`` the validated genome model; ``allow_outside_paths`` whether
    the caller lets the genome name output paths outside the run's folder
    (``morphogen run --allow-outside-paths``; false everywhere else).
    Returns: a list of problems, each ``"field.path: what was expected"``, or
    None; any problem makes ``load_genome`` raise ``GenomeError``.
    """


# --- run start -------------------------------------------------------------

@hookspec
def expectation_kinds() -> list[Any] | None:  # type: ignore[empty-body]
    """Kinds of check a genome's ``expect:`` block may use, beyond the built-in ones.

    When: once per plugin set, when the genome model is built (the kinds of
    every available plugin are valid in every genome).
    Returns: a list of :class:`morphogen.expect.ExpectationKind`, each a name
    (the ``kind:`` value), a pydantic model of its fields (a subclass of
    :class:`morphogen.expect.CheckBase` with ``kind: Literal[name]``) and a
    function (embryo, params) -> :class:`morphogen.expect.Outcome`; or None.
    """


@hookspec
def division_kinds() -> list[Any] | None:  # type: ignore[empty-body]
    """Kinds of division field a module's ``division:`` may use.

    When: once per plugin set, when the genome model is built.
    Returns: a list of pydantic models (subclasses of
    :class:`morphogen.genome.StrictModel`), each with a field
    ``kind: Literal[name]`` naming it; or None. The plugin that contributes a
    kind also acts on it (``plan_divisions``): the core only validates it.
    The first kind of the first plugin is the default (``{kind: random}``
    for the built-ins).
    """


@hookspec
def on_start(ctx: StageContext) -> None:
    """Initialise the plugin's columns for the founder cells.

    When: once, after the initial cells are placed and linked, before step 0.
    Returns: nothing.
    """


# --- stage 1: neighbours ---------------------------------------------------

@hookspec(firstresult=True)
def update_links(ctx: StageContext) -> LinkGraph | None:
    """Refresh the neighbour links if needed.

    When: first stage of every step, and once before ``on_start``.
    Gets: ``ctx.graph`` the current :class:`morphogen.neighbors.LinkGraph`
    (None before the first build), ``ctx.born`` whether cells were born since
    the last call.
    Returns: a new LinkGraph, or None to keep the current one. The first
    non-None result wins.
    """


# --- stage 2: signals ------------------------------------------------------

@hookspec
def compute_signals(ctx: StageContext) -> None:
    """Propagate signals (hop-counter gradients) over ``ctx.links``.

    When: stage 2 of every step, after the links are refreshed.
    Returns: nothing; writes the plugin's own columns in place.
    """


# --- stage 3: expression ---------------------------------------------------

@hookspec
def express_genes(ctx: StageContext) -> None:
    """Evaluate gene regulation from signals; may switch cells' modules.

    When: stage 3 of every step, after ``compute_signals``.
    Returns: nothing; writes columns (expression levels, ``cell_type``,
    ``module``) in place.
    """


# --- stage 4: fields -------------------------------------------------------

@hookspec
def compute_fields(ctx: StageContext) -> None:
    """Evaluate Boolean/vector fields of the gradients (division, stop, bone...).

    When: stage 4 of every step, after ``express_genes``. Just before it the
    core sets every cell's ``can_divide`` to True; each field plugin clears
    it where its field forbids division (keep a column of your own, like
    ``stopped``, for a lasting state).
    Returns: nothing; writes columns in place (e.g. ``can_divide``).
    """


# --- stage 5: division -----------------------------------------------------

@hookspec
def plan_divisions(ctx: StageContext) -> DivisionPlan | None:
    """Choose this step's dividing cells and their division vectors.

    When: stage 5 of every step.
    Gets: ``ctx.column("can_divide")`` (N,) bool, ``ctx.capacity_left`` how
    many cells may still be born this step.
    Returns: a :class:`morphogen.behaviour.DivisionPlan` or None. Plans of
    several plugins are concatenated; a mother named twice is an error.
    """


@hookspec
def on_divided(ctx: StageContext, mothers: np.ndarray, daughters: np.ndarray) -> None:
    """Adjust the daughters of this step's divisions.

    When: in stage 5, after daughters are placed and their columns inherited,
    before the links are rebuilt.
    Gets: ``mothers`` (M,) and ``daughters`` (M,) int indices, pairwise.
    Returns: nothing; use it for inheritance rules a Column's ``inherit``
    cannot express.
    """


# --- stage 6: mechanics ----------------------------------------------------

@hookspec
def cell_forces(ctx: StageContext) -> np.ndarray | None:
    """Forces on every cell at ``ctx.positions``.

    When: at each force evaluation of the integrator (several per step for
    multi-stage methods; ``ctx.positions`` are then trial positions).
    Returns: (N, dim) float64 array, or None. Results of all plugins are
    summed; the sum drives γ dx/dt = F. Must be finite and must not depend on
    anything but ``ctx`` (deterministic).
    """


@hookspec
def force_jacobian(ctx: StageContext) -> Any:
    """Jacobian J ≈ ∂F/∂x of this plugin's ``cell_forces`` at ``ctx.positions``.

    When: by integrators that need it (``numerics.method: implicit``, every
    substep; ``rkc``, to bound the spectral radius; the stable-dt estimate of
    the run summary), at the positions of the force evaluation.
    Returns: a scipy.sparse matrix (N·dim, N·dim), index ``cell·dim + axis``,
    symmetric negative semi-definite (for a potential, minus a positive
    semi-definite approximation of its Hessian: clamp negative curvature), or
    None when this plugin's forces do not depend on positions. Results of all
    plugins are summed. A plugin with ``cell_forces`` but no ``force_jacobian``
    makes ``method: implicit`` refuse to run (PluginError naming it).
    """


@hookspec
def constrain_positions(ctx: StageContext) -> np.ndarray | None:
    """Project positions onto hard constraints after the integrator moved them.

    When: stage 6, once per step after the integrator; ``ctx.positions`` are
    the integrated positions.
    Returns: the corrected (N, dim) positions, or None if nothing changed.
    Plugins run in sequence, each on the previous one's output.
    """


@hookspec
def potential_energy(ctx: StageContext) -> float | None:
    """Potential energy of the configuration at ``ctx.positions`` (diagnostic).

    When: on demand (``Simulation.energy()``, the final embryo, stability checks).
    Returns: a float (units of k · length²) or None; results are summed.
    """


# --- stage 7: step end -----------------------------------------------------

@hookspec
def on_step_end(ctx: StageContext) -> None:
    """Observe the finished step (recorders, checkpoints).

    When: stage 7 of every step, after mechanics.
    Returns: nothing.
    """


@hookspec
def should_stop(ctx: StageContext) -> str | None:
    """Ask to stop development after this step.

    When: stage 7 of every step, after ``on_step_end``.
    Returns: a reason (str), or None to go on; the first reason wins.
    """


@hookspec
def on_stage_end(ctx: StageContext, stage: str) -> None:
    """Observe the state right after one stage (recorders, debuggers).

    When: after every stage of a step that ran, in stage order, with the
    stage's name from :data:`STAGES` (``"neighbours"`` once per step, before
    signals; ``"division"`` after the post-division link rebuild;
    ``"step_end"`` after ``should_stop``, while ``ctx.step`` is still the
    finished step's index). A stage skipped because no plugin implements it
    gets no call, and the hook costs nothing when no plugin implements it.
    Time spent here is not counted in ``Simulation.timings``.
    Gets: ``stage`` the stage name.
    Returns: nothing; must not change the state.
    """


@hookspec
def on_removed(ctx: StageContext, cells: np.ndarray, positions: np.ndarray,
               reason: str) -> None:
    """Observe cells cut out of the embryo (an ablation).

    When: right after :meth:`morphogen.scheduler.Simulation.remove_cells`,
    between steps (``ctx.step`` finished steps); ``ctx.positions`` and the
    columns are the remaining cells', the links are rebuilt at the next step.
    Gets: ``cells`` (M,) the removed cells' ``id`` values, ``positions``
    (M, dim) their last positions, ``reason`` what cut them (e.g. the
    ablation's selector).
    Returns: nothing; must not change the state.
    """


@hookspec
def on_finish(ctx: StageContext, embryo: Embryo) -> None:
    """Receive the final embryo.

    When: once, after the last step.
    Returns: nothing; must not change the embryo (it is development's result:
    what the physical body makes of it is compiled from it by
    :func:`morphogen.physics.compile_body`, which only reads it).
    """


#: Hook names whose result for a stage is collected by the core.
ALL_HOOKS: tuple[str, ...] = tuple(
    name for name, obj in list(globals().items())
    if callable(obj) and hasattr(obj, PROJECT + "_spec")
)
