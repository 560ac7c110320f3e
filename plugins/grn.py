"""Programmed differentiation (PF-II): a feed-forward gene regulatory network.

Three layers, no recurrence, evaluated in every cell of the module's region:

1. inputs: the module's gradient counters g_a (or concentrations
   c_a = exp(−κ g_a) with ``input: concentration``) and, where a gene names
   one (``env:light``), an environment signal: the cell's distance to it
   (length units, read as it is);
2. segmentation genes B_i = σ(s · (Σ_a w_ia x_a − θ_i)), each splitting the
   region into two unequal halves;
3. identity genes I_k = σ(s · (Σ_i v_ki B_i − θ_k)), combinations of the B_i.

σ is the logistic function and s the ``steepness``. A cell's identity is its
most expressed identity gene if that reaches ``min_expression``; its
``cell_type`` is then ``"<module>.<identity>"``, else the module's own type.
A cell not reached by one of the gradients a gene reads does not express it.

Module triggers (SA_k + PF_k): ``triggers: {identity: module}`` switches the
cells of that identity region to the sub-module, once, when the region has
finished growing (no cell of the module can divide any more), or at once
with ``trigger_when: always``. The switched cells start afresh in the
sub-module: their stop flag is cleared and its own gradients, division field
and GRN take over.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from morphogen.plugins.environment import signal_columns
from morphogen.plugins.gradients import axes_of, axis_name, concentration
from pydantic import Field, PrivateAttr, model_validator

from morphogen import Behaviour, Column, hookimpl, kernels
from morphogen.bits import same_bits
from morphogen.ordered import row_products
from morphogen.rows import any_true
from morphogen.strict import StrictModel


class Gene(StrictModel):
    """One gene: a threshold on a weighted sum of the layer below."""

    name: str = Field(pattern=r"^[A-Za-z0-9_]+$", description="Gene name (letters, digits, _).")
    weights: dict[str, float] = Field(
        default_factory=dict, description="Input name -> weight (gradient letters, or "
        "environment signals env:<name> (a distance), for segmentation genes; segmentation "
        "gene names for identity genes).")
    threshold: float = Field(default=0.0, description="Threshold θ of the weighted sum.")
    all_of: list[str] | None = Field(
        default=None, description="Shorthand for identity genes: on where every listed gene "
        "is on ('!name': off); sets weights ±1 and the threshold.")

    @model_validator(mode="after")
    def _expand(self) -> Gene:
        if self.all_of is not None:
            if self.weights:
                raise ValueError("give either weights or all_of, not both")
            on = [g for g in self.all_of if not g.startswith("!")]
            self.weights = {g.lstrip("!"): (1.0 if not g.startswith("!") else -1.0)
                            for g in self.all_of}
            self.threshold = len(on) - 0.5
            self.all_of = None
        if not self.weights:
            raise ValueError("a gene needs weights (or all_of)")
        return self


class GRNParams(StrictModel):
    """The gene regulatory network of a module."""

    input: Literal["counter", "concentration"] = Field(
        default="counter", description="What the segmentation genes read: hop counters g or "
        "concentrations exp(-kappa g) (kappa of the module's gradients).")
    steepness: float = Field(default=8.0, gt=0, description="Steepness s of the logistic "
                             "functions.")
    segmentation: list[Gene] = Field(min_length=1, description="Segmentation genes B_i.")
    identity: list[Gene] = Field(min_length=1, description="Identity genes I_k; their names "
                                 "are the module's cell types.")
    min_expression: float = Field(default=0.5, gt=0, lt=1, description="Least expression of "
                                  "the top identity gene for a cell to take its type.")
    triggers: dict[str, str] = Field(default_factory=dict, description="Identity gene -> "
                                     "sub-module its cells switch to.")
    trigger_when: Literal["grown", "always"] = Field(
        default="grown", description="'grown': once no cell of the module can divide; "
        "'always': as soon as cells express the identity.")
    trigger_missing: Literal["skip", "nearest"] = Field(
        default="skip", description="A trigger whose identity has no cell when the module "
        "triggers (its corner never formed in a body that grew short on one axis): 'skip' "
        "grows no sub-module there; 'nearest' founds it on the module's cell expressing "
        "that identity most (of those whose own identity triggers nothing, so no other "
        "limb's region is taken) and the cells linked to it.")
    retrigger: bool = Field(default=False, description="Regrow lost sub-modules: the cells "
                            "linked to a sub-module this module triggered remember it (their "
                            "socket), and a socket whose sub-module was cut away switches to "
                            "it again, so an ablated limb regrows from its stump.")

    _matrices: dict = PrivateAttr(default_factory=dict)

    def matrices(self, letters: list[str]):
        """:func:`weight_matrices` for these gradient letters, computed once per network."""
        key = tuple(letters)
        if key not in self._matrices:
            self._matrices[key] = weight_matrices(self, letters)
        return self._matrices[key]


@hookimpl
def declare_behaviour() -> Behaviour:
    return Behaviour(name="grn", params=GRNParams,
                     columns=(Column("triggered", np.bool_, False, "copy"),),
                     description="Feed-forward GRN: gradients -> segmentation genes -> "
                     "identity genes -> cell type; identity nodes trigger sub-modules (PF-II).")


def expression_column(module: str) -> str:
    return f"expression:{module}"


def _params(genome, module: str) -> GRNParams | None:
    return genome.modules[module].behaviours.grn


@hookimpl
def genome_columns(genome) -> list[Column]:
    columns = []
    for module in genome.module_names:
        params = _params(genome, module)
        if params is not None:
            n = len(params.segmentation) + len(params.identity)
            columns.append(Column(expression_column(module), np.float32, 0.0, "copy", (n,)))
            if params.retrigger:
                columns.append(Column(socket_column(module), np.int64, -1, "copy"))
    return columns


@hookimpl
def genome_cell_types(genome) -> dict[str, list[str]]:
    return {module: [g.name for g in params.identity]
            for module in genome.module_names
            if (params := _params(genome, module)) is not None}


@hookimpl
def check_genome(genome) -> list[str] | None:
    problems = []
    for module in genome.module_names:
        params = _params(genome, module)
        if params is None:
            continue
        where = f"development.modules.{module}.behaviours.grn"
        letters = [a.source for a in axes_of(genome, module)]
        if not letters and any(not k.startswith("env:") for gene in params.segmentation
                               for k in gene.weights):
            problems.append(f"{where}: the module's GRN reads its gradients, but the module "
                            "does not enable `gradients`")
        seg = [g.name for g in params.segmentation]
        ident = [g.name for g in params.identity]
        for layer, names in (("segmentation", seg), ("identity", ident)):
            if len(set(names)) != len(names):
                problems.append(f"{where}.{layer}: gene names repeat")
        signals = signal_columns(genome)
        for i, gene in enumerate(params.segmentation):
            for key in gene.weights:
                if key.startswith("env:") and key not in signals:
                    problems.append(f"{where}.segmentation.{i}.weights: {key!r} is not a "
                                    "signal of the environment ("
                                    f"{', '.join(sorted(signals)) or 'it has none'})")
                elif letters and not key.startswith("env:") and key not in letters:
                    problems.append(f"{where}.segmentation.{i}.weights: {key!r} is not a "
                                    f"gradient of module {module} ({', '.join(letters)})")
        for i, gene in enumerate(params.identity):
            for key in gene.weights:
                if key not in seg:
                    problems.append(f"{where}.identity.{i}.weights: {key!r} is not a "
                                    f"segmentation gene ({', '.join(seg)})")
        for identity, target in params.triggers.items():
            if identity not in ident:
                problems.append(f"{where}.triggers.{identity}: not an identity gene")
            if target not in genome.modules:
                problems.append(f"{where}.triggers.{identity}: {target!r} is not a module")
            elif target == module:
                problems.append(f"{where}.triggers.{identity}: a module cannot trigger itself")
    return problems or None


def _logistic(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def weight_matrices(params: GRNParams, letters: list[str]):
    """The network as matrices.

    Returns:
        W (n_B, A) segmentation weights over the gradient letters, θ_B (n_B,),
        V (n_I, n_B) identity weights, θ_I (n_I,).
    """
    seg_names = [g.name for g in params.segmentation]
    w = np.array([[g.weights.get(a, 0.0) for a in letters] for g in params.segmentation])
    v = np.array([[g.weights.get(b, 0.0) for b in seg_names] for g in params.identity])
    return (w, np.array([g.threshold for g in params.segmentation]),
            v, np.array([g.threshold for g in params.identity]))


def evaluate(params: GRNParams, inputs: np.ndarray, reached: np.ndarray,
             matrices, compiled: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Run the three layers on n cells, each cell on its own: a row of the results
    depends on that cell's row of the inputs only (the weighted sums are added input by
    input, :func:`morphogen.ordered.row_products`), so any subset of cells gets the bits
    of the whole.

    Args:
        params: the module's GRN.
        inputs: (n, A) input values per gradient axis.
        reached: (n, A) bool, False where the counter is −1.
        matrices: :func:`weight_matrices` of ``params``.
        compiled: the layers' sums as compiled loops (:func:`morphogen.kernels.row_logits`,
            the same bits).

    Returns:
        (n, n_B) segmentation and (n, n_I) identity expression levels in [0, 1].
    """
    w, theta_b, v, theta_i = matrices
    s = params.steepness
    if compiled:
        logit, off = kernels.segmentation_logits(inputs, reached, w, theta_b, s)
    else:
        logit = _row_logits(np.where(reached, inputs, 0.0), w, theta_b, s)
        off = np.zeros(logit.shape, dtype=bool)
        for a in range(w.shape[1]):
            off |= ~reached[:, a:a + 1] & (w[:, a] != 0)
    seg = _logistic(logit)
    seg[off] = 0.0  # a gene that reads an axis the cell has not been reached by stays off
    logits = kernels.row_logits if compiled else _row_logits
    return seg, _logistic(logits(seg, v, theta_i, s))


def _row_logits(x: np.ndarray, w: np.ndarray, theta: np.ndarray, s: float) -> np.ndarray:
    """(n, m) s · (x @ wᵀ − θ), the products added in column order."""
    return s * (row_products(x, w) - theta)


@dataclass
class _Expressed:
    """What module m's network gave at the last evaluation, per cell of that step.

    ``module`` (N,) and ``g_all`` (A, N) are the inputs it saw, ``cells`` the indices
    of module m's cells among them; ``expression`` (N, n_B + n_I), ``types`` (N,) and
    ``identity`` (N,) its outputs, valid for the cells of module m."""

    module: np.ndarray
    g_all: np.ndarray
    cells: np.ndarray
    expression: np.ndarray
    types: np.ndarray
    identity: np.ndarray


@hookimpl
def express_genes(ctx) -> None:
    genome = ctx.genome
    module = ctx.module
    cell_type = ctx.column("cell_type")
    for m, name in enumerate(genome.module_names):
        params = ctx.module_params[m]
        if params is None:
            continue
        letters, columns = _inputs_of(ctx, m)
        g_all = np.array([ctx.column(c) for c in columns])  # (A, N) every cell's counters
        # the network is a pure function of each cell's counters: only the cells whose
        # module or counters changed since the last evaluation are evaluated and
        # written again (the others' columns hold their outputs already)
        memo = ctx.memo.get(("grn", m))
        if not _unchanged(memo, module, g_all):
            cells = np.flatnonzero(module == m)
            if not len(cells):
                continue
            stale = cells[_stale(memo, m, module, g_all)[cells]]
            if memo is None or len(stale) or len(memo.module) != len(module):
                memo = ctx.memo[("grn", m)] = _evaluated(ctx, m, params, letters, memo,
                                                         module, g_all, cells, stale)
                ctx.column(expression_column(name))[stale] = memo.expression[stale]
                cell_type[stale] = memo.types[stale]
            else:  # every cell of m has its inputs and outputs of the last evaluation
                memo.module, memo.g_all, memo.cells = module.copy(), g_all, cells
        if params.triggers:
            _trigger(ctx, m, memo.cells, params, memo.identity[memo.cells])


def _unchanged(memo: _Expressed | None, module: np.ndarray, g_all: np.ndarray) -> bool:
    """Whether every cell's module and counters are those ``memo`` last saw."""
    return (memo is not None and len(memo.module) == len(module)
            and same_bits(memo.module, module) and same_bits(memo.g_all, g_all))


def _stale(memo: _Expressed | None, m: int, module: np.ndarray, g_all: np.ndarray
           ) -> np.ndarray:
    """(N,) bool: the cells whose outputs ``memo`` does not hold (all without one)."""
    n = len(module)
    if memo is None or len(memo.module) > n:
        return np.ones(n, dtype=bool)
    seen = len(memo.module)
    stale = np.ones(n, dtype=bool)
    stale[:seen] = (memo.module != m) | (g_all[:, :seen] != memo.g_all).any(axis=0)
    return stale


def _evaluated(ctx, m: int, params: GRNParams, letters: list[str], memo: _Expressed | None,
               module: np.ndarray, g_all: np.ndarray, cells: np.ndarray, rows: np.ndarray
               ) -> _Expressed:
    """``memo``'s outputs grown to the N cells of ``module``, with ``rows`` (indices
    among module m's ``cells``) evaluated afresh."""
    n = len(module)
    n_genes = len(params.segmentation) + len(params.identity)
    expression = np.zeros((n, n_genes))
    types = np.zeros(n, dtype=np.int64)
    identity = np.full(n, -1, dtype=np.int64)
    if memo is not None and len(memo.module) <= n:
        seen = len(memo.module)
        expression[:seen], types[:seen], identity[:seen] = (
            memo.expression, memo.types, memo.identity)
    if len(rows):
        g = np.ascontiguousarray(g_all[:, rows].T)
        expression[rows], types[rows], identity[rows] = _express(ctx, m, params, letters, g)
    return _Expressed(module.copy(), g_all, cells, expression, types, identity)


def _inputs_of(ctx, m: int) -> tuple[list[str], list[str]]:
    """Inputs of module ``m``'s network: its gradient letters, then the environment
    signals its genes read (``env:<name>``), and the names of their columns
    (memoised)."""
    found = ctx.memo.get(("grn inputs", m))
    if found is None:
        genome = ctx.genome
        name = genome.module_names[m]
        letters = [a.source for a in axes_of(genome, name)]
        columns = [axis_name(genome, name, a) for a in letters]
        signals = list(dict.fromkeys(k for gene in ctx.module_params[m].segmentation
                                     for k in gene.weights if k.startswith("env:")))
        found = ctx.memo[("grn inputs", m)] = (letters + signals, columns + signals)
    return found


def _express(ctx, m: int, params: GRNParams, letters: list[str], g: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Expression levels, cell types and identities of module ``m``'s cells.

    Args:
        g: (n, A) the cells' counters (−1 where unreached), then their signal
            distances (the ``env:`` inputs, always reached).

    Returns:
        (n, n_B + n_I) expression, (n,) cell types, (n,) identity gene index (−1: none).
    """
    name = ctx.genome.module_names[m]
    grad = ctx.genome.modules[name].behaviours.gradients
    signal, codes = _constants(ctx, m, params, letters)
    reached = (g >= 0) | signal if any_true(signal) else g >= 0
    inputs = (concentration(g, grad.kappa) if params.input == "concentration"
              else g.astype(np.float64))
    if any_true(signal):
        inputs[:, signal] = g[:, signal]
    compiled = ctx.graph is not None and ctx.graph.compiled
    seg, ident = evaluate(params, inputs, reached, params.matrices(letters), compiled=compiled)
    expression = np.concatenate([seg, ident], axis=1)
    if compiled:
        types, identity = kernels.identities(ident, params.min_expression, codes,
                                             ctx.module_type[m])
        return expression, types, identity
    top = np.argmax(ident, axis=1)
    on = ident.max(axis=1) >= params.min_expression  # the top gene's level
    types = np.where(on, codes[top], ctx.module_type[m])
    identity = np.where(on, top, -1)
    return expression, types, identity


def _constants(ctx, m: int, params: GRNParams, letters: list[str]
               ) -> tuple[np.ndarray, np.ndarray]:
    """(A,) bool: which inputs of module ``m`` are environment signals, and (n_I,) the
    ``cell_type`` of each identity gene (once per run)."""
    found = ctx.memo.get(("grn constants", m))
    if found is None:
        name = ctx.genome.module_names[m]
        found = ctx.memo[("grn constants", m)] = (
            np.array([a.startswith("env:") for a in letters], dtype=bool),
            np.array([ctx.type_index[f"{name}.{gene.name}"] for gene in params.identity]))
    return found


def _trigger(ctx, m: int, cells: np.ndarray, params: GRNParams, identity: np.ndarray) -> None:
    triggered = ctx.column("triggered")
    if any_true(triggered[cells]):
        if params.retrigger:
            _trigger_again(ctx, m, cells, params, identity)
        return
    if params.trigger_when == "grown" and any_true(ctx.column("can_divide")[cells]):
        return
    names = [g.name for g in params.identity]
    modules = list(ctx.genome.module_names)
    module = ctx.module
    switched = False
    for gene, target in params.triggers.items():
        chosen = cells[identity == names.index(gene)]
        if not len(chosen) and params.trigger_missing == "nearest":
            chosen = _nearest_patch(ctx, m, cells, params, identity, names.index(gene))
        if not len(chosen):
            continue
        _switch(ctx, chosen, modules.index(target))
        switched = True
    triggered[cells[module[cells] == m]] = True
    if switched:
        ctx.invalidate_links()


def _nearest_patch(ctx, m: int, cells: np.ndarray, params: GRNParams, identity: np.ndarray,
                   gene: int) -> np.ndarray:
    """Cells (indices) of module ``m`` that found the sub-module of identity gene
    ``gene`` when no cell has that identity: the free cell (its identity, if any,
    triggers nothing) expressing ``gene`` most, lowest index on a tie, and the free
    cells linked to it."""
    names = [g.name for g in params.identity]
    claimed = np.array([names.index(g) for g in params.triggers])
    free = cells[~np.isin(identity, claimed) & (ctx.module[cells] == m)]
    if not len(free):
        return free
    column = ctx.column(expression_column(ctx.genome.module_names[m]))
    level = column[free, len(params.segmentation) + gene]
    return _patch(ctx, free[np.argmax(level)], free, 1)


def _patch(ctx, centre: int, within: np.ndarray, hops: int) -> np.ndarray:
    """Cells (indices) of ``within`` (indices) at most ``hops`` links from cell
    ``centre`` over links inside ``within``."""
    from morphogen.plugins.meristem import widen

    inside = np.zeros(ctx.n_cells, bool)
    inside[within] = True
    start = np.zeros(ctx.n_cells, bool)
    start[centre] = True
    return np.flatnonzero(widen(start, ctx.links, inside, hops))


def _switch(ctx, cells: np.ndarray, target: int) -> None:
    """Turn ``cells`` into fresh cells of module ``target``: its cell type, free to
    divide, not stopped, not triggered (its own patterning starts afresh)."""
    ctx.module[cells] = target
    ctx.column("cell_type")[cells] = ctx.module_type[target]
    ctx.column("can_divide")[cells] = True
    ctx.column("triggered")[cells] = False
    if ctx.has_column("stopped"):
        ctx.column("stopped")[cells] = False


#: Hops around a lost socket's outermost cell that regrow the limb (a patch the size
#: of the corner region that first grew it).
STUMP_HOPS = 1


def stump(ctx, socket: np.ndarray, body: np.ndarray, hops: int = STUMP_HOPS) -> np.ndarray:
    """The cells of ``socket`` (indices) that found or regrow a limb: those within
    ``hops`` links (inside ``socket``) of its cell farthest from the centre of the
    ``body`` module's cells (indices or an (N,) mask)."""
    x = ctx.positions
    centre = x[body].mean(axis=0)
    tip = socket[np.argmax(np.einsum("ij,ij->i", x[socket] - centre, x[socket] - centre))]
    return _patch(ctx, tip, socket, hops)


def socket_column(module: str) -> str:
    """Column of a module's cells: the sub-module linked to them (their limb), or -1."""
    return f"socket:{module}"


def _detached(sockets: np.ndarray, linked: np.ndarray, i: np.ndarray,
              j: np.ndarray) -> np.ndarray:
    """(N,) bool: socket cells with no path through socket cells to one still linked
    to the sub-module (the usual answer, none, without labelling the pieces).

    Args:
        sockets, linked: (N,) bool; ``linked`` ⊂ ``sockets``.
        i, j: (L,) int link ends.
    """
    both = sockets[i] & sockets[j]
    si, sj = i[both], j[both]
    reached = linked.copy()
    count = int(reached.sum())
    while True:
        reached[si[reached[sj]]] = True
        reached[sj[reached[si]]] = True
        now = int(reached.sum())
        if now == count:
            return sockets & ~reached
        count = now


def _trigger_again(ctx, m: int, cells: np.ndarray, params: GRNParams,
                   identity: np.ndarray) -> None:
    """Regrow lost sub-modules from their sockets.

    Every cell of module ``m`` linked to a cell of a sub-module it triggered
    remembers it (its socket column). A connected piece of socket cells of
    sub-module t with no link to any cell of t any more (the limb was cut away),
    once it can no longer divide, regrows the limb: its outermost cell and its
    neighbours in the piece (:func:`stump`) switch to t, like a trigger.
    """
    from morphogen.plugins.meristem import region_pieces

    modules = list(ctx.genome.module_names)
    module = ctx.module
    socket = ctx.column(socket_column(modules[m]))
    # a pure function of the links, the modules and the sockets: a call that found no
    # socket detached and changed no socket does the same again while none changed
    key = (hash(module.tobytes()), hash(socket.tobytes()))
    quiet = ctx.memo.get(("grn sockets", m))
    if quiet is not None and quiet[0] is ctx.graph and quiet[1] == key:
        return
    can_divide = ctx.column("can_divide")
    i, j = ctx.links[:, 0], ctx.links[:, 1]
    mine = module == m
    switched = detached = False
    for t in sorted({modules.index(target) for target in params.triggers.values()}):
        limb = module == t
        linked = np.zeros(ctx.n_cells, bool)
        linked[i[mine[i] & limb[j]]] = True
        linked[j[mine[j] & limb[i]]] = True
        socket[linked] = t
        sockets = mine & (socket == t)
        if not sockets.any() or not _detached(sockets, linked, i, j).any():
            continue
        detached = True
        piece = region_pieces(ctx.links, sockets, ctx.n_cells)
        attached = np.unique(piece[linked & sockets])
        lost = sockets & ~np.isin(piece, attached)
        for label in np.unique(piece[lost]):
            chosen = np.flatnonzero(lost & (piece == label))
            if can_divide[chosen].any():
                continue  # still growing back
            chosen = stump(ctx, chosen, mine)
            _switch(ctx, chosen, t)
            socket[chosen] = -1
            switched = True
    unchanged = not detached and hash(socket.tobytes()) == key[1]
    ctx.memo[("grn sockets", m)] = (ctx.graph, key) if unchanged else None
    if switched:
        ctx.invalidate_links()
