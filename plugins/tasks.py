"""Built-in tasks and fitness functions of sweeps and searches.

An ordinary search plugin (hooks of :mod:`morphogen.search.hookspecs`). Tasks:

- ``walk``: the ``floor`` scene; fitness ``distance``.
- ``stairs``: the ``stairs`` scene (three 5 cm steps, the first 5 cm ahead of
  the body's front); fitness ``straightness``, the paper's Fig. 6 challenge
  (0 for a body that did not move; ``climb``, ``climb_max`` and
  ``steps_reached`` measure the climb itself).
- ``kick``: the ``ball`` scene (0.2 m, 2 kg ball just ahead); fitness
  ``ball_displacement``.

Fitness functions read the behaviour run's metrics (metres, seconds); larger
is better.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from morphogen.plugins.physics_settings import WalksCheck

from morphogen.hookspecs import hookimpl
from morphogen.search.tasks import Fitness, Task


def straightness(metrics: Mapping[str, Any], result: Any) -> float:
    """Net horizontal COM displacement / COM path length (dimensionless, 0 to 1); 0 for
    a body that did not move (``straightness_valid`` False: its net displacement is
    under a quarter of its body length or 1 cm), whose ratio is that of a jiggle."""
    if not metrics["straightness_valid"]:
        return 0.0
    return float(metrics["straightness"])


def distance(metrics: Mapping[str, Any], result: Any) -> float:
    """Net horizontal COM displacement, m."""
    return float(metrics["distance"])


#: upright_distance: the share of its start height the COM must keep to count in full
#: (the default of the ``walks`` expectation, which tools/walk_seeds.py applies).
UPRIGHT: float = WalksCheck.model_fields["height"].default


def upright_distance(metrics: Mapping[str, Any], result: Any) -> float:
    """Net horizontal COM displacement, m, times min(1, lowest COM height / (0.7 x its
    start height)): a walk counts in full while the body stays up, a fall (whose
    tumble also carries the COM) counts less the lower it went."""
    kept = metrics["com_min_height"] / (UPRIGHT * metrics["com_start"][2])
    return float(metrics["distance"]) * min(1.0, max(float(kept), 0.0))


def forward(metrics: Mapping[str, Any], result: Any) -> float:
    """COM displacement along +x (ahead, toward the stairs), m; negative when it backs off."""
    return float(metrics["com_end"][0] - metrics["com_start"][0])


def climb(metrics: Mapping[str, Any], result: Any) -> float:
    """Rise of the COM from its height once settled under gravity to the end, m (on
    stairs: how far up it stayed)."""
    return float(metrics["climb"])


def climb_max(metrics: Mapping[str, Any], result: Any) -> float:
    """Highest COM height once settled under gravity minus the settled height, m (on
    stairs: how far up it got, even if it fell back)."""
    return float(metrics["climb_max"])


def steps_reached(metrics: Mapping[str, Any], result: Any) -> float:
    """The highest step the body stood on: its COM over the tread's middle, upright (0 to
    the step count; 0 without stairs)."""
    value = metrics.get("steps_reached")
    return 0.0 if value is None else float(value)


def ball_displacement(metrics: Mapping[str, Any], result: Any) -> float:
    """Horizontal displacement of the ball, m (0 without a ball)."""
    value = metrics.get("ball_displacement")
    return 0.0 if value is None else float(value)


@hookimpl
def search_fitness() -> list[Fitness]:
    return [Fitness(f.__name__, f, " ".join((f.__doc__ or "").split()))
            for f in (straightness, distance, upright_distance, forward, climb, climb_max,
                      steps_reached, ball_displacement)]


@hookimpl
def search_tasks() -> list[Task]:
    return [
        Task("walk", "floor", "distance", "walk on the flat floor: net distance, m"),
        Task("stairs", "stairs", "straightness",
             "stair climbing (the paper's Fig. 6 challenge): straightness of the walk"),
        Task("kick", "ball", "ball_displacement", "kick the ball: its displacement, m"),
    ]
