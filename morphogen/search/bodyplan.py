"""Body plans and the mutation operators that change them.

A body plan is the discrete part of a genome that evolution may change:

- the root module's limb triggers
  (``development.modules.<root>.behaviours.grn.triggers``,
  identity region -> limb module): how many limbs and where;
- the size of each module by quorum sensing (``behaviours.gradients.g_max``).

Operators (:data:`OPERATORS`), one applied per mutation, picked uniformly
among those that apply:

- ``move``: a trigger moves to another untriggered identity region, one that
  differs in one letter where the names are equally long (``WSF`` -> ``WMF``);
  the gait's muscle groups of that limb (``WSF.F``, ``WSF.B``) are renamed
  with it, so the moved leg keeps its schedule;
- ``add``: a new trigger on an untriggered region, for one of the limb modules
  already triggered (its muscles take the gait's defaults);
- ``remove``: a trigger goes (at least one is kept);
- ``swap``: a trigger switches to another limb module;
- ``limb_size``: a triggered module's g_max ± 1 (at least 2);
- ``body_size``: the root's g_max ± 1 (at least 3).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from morphogen.search.paths import set_path

OPERATORS = ("move", "add", "remove", "swap", "limb_size", "body_size")


@dataclass(frozen=True)
class BodyPlan:
    """The discrete, mutable part of a genome.

    Attributes:
        root: the root module's name.
        identities: the root GRN's identity names (where limbs may go).
        triggers: ``(identity, module)`` pairs, in order.
        g_max: ``(module, g_max)`` for every module that has one.
        renames: ``(original region, current region)`` of moved triggers, for
            the gait's group names.
    """

    root: str
    identities: tuple[str, ...]
    triggers: tuple[tuple[str, str], ...]
    g_max: tuple[tuple[str, int], ...]
    renames: tuple[tuple[str, str], ...] = ()

    @classmethod
    def of(cls, data: Mapping[str, Any]) -> BodyPlan:
        """The plan written in a genome file's data (version 2)."""
        modules = data["development"]["modules"]
        root = next(iter(modules))
        grn = (modules[root].get("behaviours") or {}).get("grn") or {}
        identities = tuple(i["name"] for i in grn.get("identity") or [] if "name" in i)
        triggers = tuple((str(k), str(v)) for k, v in (grn.get("triggers") or {}).items())
        g_max = []
        for name, module in modules.items():
            grad = (module.get("behaviours") or {}).get("gradients") or {}
            if isinstance(grad.get("g_max"), int) and not isinstance(grad["g_max"], bool):
                g_max.append((str(name), int(grad["g_max"])))
        return cls(root=str(root), identities=identities, triggers=triggers,
                   g_max=tuple(g_max))

    def text(self) -> str:
        """Compact description: ``WSF:short_limb ESB:short_limb | body=6 short_limb=10``."""
        trig = " ".join(f"{i}:{m}" for i, m in self.triggers)
        size = " ".join(f"{m}={g}" for m, g in self.g_max)
        return f"{trig} | {size}".strip(" |")

    def apply(self, data: Any, *, rename: bool = True) -> None:
        """Write the plan into plain genome ``data`` (in place).

        ``rename=False`` leaves the gait's group names as they are (call
        :meth:`rename_groups` later: genes name the groups as in the file).
        """
        if self.triggers or self._had_triggers(data):
            set_path(data, f"development.modules.{self.root}.behaviours.grn.triggers",
                     dict(self.triggers))
        for module, g in self.g_max:
            set_path(data, f"development.modules.{module}.behaviours.gradients.g_max", g)
        if rename:
            self.rename_groups(data)

    def rename_groups(self, data: Any) -> None:
        """Rename the gait's muscle groups of moved limbs (``WSF.F`` -> ``WMF.F``)."""
        renames = dict(self.renames)
        if not renames:
            return
        gait = (data.get("controller") or {}).get("gait")
        if not isinstance(gait, dict) or not isinstance(gait.get("groups"), dict):
            return
        groups = {}
        for name, schedule in gait["groups"].items():
            region, dot, side = str(name).partition(".")
            groups[f"{renames.get(region, region)}{dot}{side}"] = schedule
        gait["groups"] = groups

    def _had_triggers(self, data: Any) -> bool:
        grn = (data["development"]["modules"][self.root].get("behaviours") or {}).get("grn") \
            or {}
        return "triggers" in grn

    # -- mutation ------------------------------------------------------------
    def limb_modules(self) -> list[str]:
        return sorted({m for _, m in self.triggers})

    def applicable(self) -> list[str]:
        free = self._free()
        ops = []
        if self.triggers and free:
            ops += ["move", "add"]
        if len(self.triggers) > 1:
            ops.append("remove")
        if self.triggers and len(self.limb_modules()) > 1:
            ops.append("swap")
        if any(m in self.limb_modules() for m, _ in self.g_max):
            ops.append("limb_size")
        if any(m == self.root for m, _ in self.g_max):
            ops.append("body_size")
        return ops

    def _free(self) -> list[str]:
        used = {i for i, _ in self.triggers}
        return [i for i in self.identities if i not in used]

    def mutate(self, rng: np.random.Generator) -> tuple[BodyPlan, str]:
        """One random operator applied; the new plan and the operator's name.

        Returns ``(self, '')`` when no operator applies.
        """
        ops = self.applicable()
        if not ops:
            return self, ""
        op = ops[int(rng.integers(len(ops)))]
        trig = list(self.triggers)
        if op in ("move", "remove", "swap"):
            k = int(rng.integers(len(trig)))
        if op == "move":
            old, module = trig[k]
            free = self._free()
            near = [i for i in free if len(i) == len(old)
                    and sum(a != b for a, b in zip(i, old, strict=True)) == 1]
            pool = near or free
            new = pool[int(rng.integers(len(pool)))]
            trig[k] = (new, module)
            renames = dict(self.renames)
            original = next((o for o, cur in renames.items() if cur == old), old)
            renames[original] = new
            return replace(self, triggers=tuple(trig),
                           renames=tuple(sorted(renames.items()))), op
        if op == "add":
            free = self._free()
            limbs = self.limb_modules()
            trig.append((free[int(rng.integers(len(free)))],
                         limbs[int(rng.integers(len(limbs)))]))
            return replace(self, triggers=tuple(trig)), op
        if op == "remove":
            del trig[k]
            return replace(self, triggers=tuple(trig)), op
        if op == "swap":
            identity, module = trig[k]
            others = [m for m in self.limb_modules() if m != module]
            trig[k] = (identity, others[int(rng.integers(len(others)))])
            return replace(self, triggers=tuple(trig)), op
        limb = op == "limb_size"
        choices = [i for i, (m, _) in enumerate(self.g_max)
                   if (m in self.limb_modules()) == limb and (limb or m == self.root)]
        i = choices[int(rng.integers(len(choices)))]
        module, g = self.g_max[i]
        step = 1 if rng.random() < 0.5 else -1
        sizes = list(self.g_max)
        sizes[i] = (module, max(2 if limb else 3, g + step))
        return replace(self, g_max=tuple(sizes)), op
