"""Calling the plugins' run hooks: each call's exceptions and overruns blamed on its plugin."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from morphogen.context import StageContext
from morphogen.data import Data
from morphogen.errors import MorphogenError, PluginError, plugin_deadline
from morphogen.model import Model


def call_each(model: Model, data: Data, hook_name: str, **kwargs: Any
              ) -> list[tuple[str, Any]]:
    """Every enabled implementation of ``hook_name``, in order: (plugin, result) for
    each that returned something."""
    out = []
    for fn, ctx, name in data.hooks[hook_name]:
        result = call(model, data, fn, ctx, name, hook_name, kwargs)
        if result is not None:
            out.append((name, result))
    return out


def call(model: Model, data: Data, fn: Callable, ctx: StageContext, name: str,
         hook_name: str, kwargs: dict[str, Any] | None = None) -> Any:
    """One plugin's hook: its exceptions and overruns blamed on it, with the state saved.

    A plugin that raises anything but a MorphogenError, or runs longer than
    ``development.limits.plugin_time_limit`` seconds, stops the run with a
    PluginError naming the plugin, the hook (and so the stage) and the step; the
    error carries the state at the start of the hook (``last_good``).
    """
    limit = model.plugin_time_limit
    t0 = time.perf_counter() if limit else 0.0
    try:
        if limit:
            with plugin_deadline(limit, name, hook_name, data.step):
                result = fn(ctx=ctx, **kwargs) if kwargs else fn(ctx)
        else:  # no deadline: the call alone (it runs several times a step)
            result = fn(ctx=ctx, **kwargs) if kwargs else fn(ctx)
    except MorphogenError as exc:
        if isinstance(exc, PluginError) and exc.last_good is None:
            exc.last_good = data.state.snapshot()
            exc.step = data.step if exc.step is None else exc.step
        raise
    except Exception as exc:
        raise PluginError(f"plugin {name!r} raised {type(exc).__name__} in {hook_name} at "
                          f"step {data.step}: {exc}", step=data.step, plugin=name,
                          hook=hook_name, last_good=data.state.snapshot()) from exc
    elapsed = time.perf_counter() - t0 if limit else 0.0
    if limit and elapsed > limit:
        raise PluginError(f"plugin {name!r} took {elapsed:.3g} s in "
                          f"{hook_name} at step {data.step}, over run.plugin_time_limit = "
                          f"{limit:g} s", step=data.step, plugin=name, hook=hook_name,
                          last_good=data.state.snapshot())
    return result
