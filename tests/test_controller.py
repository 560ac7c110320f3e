"""The controller interface: sensors in, activations and hoof friction out, every frame.

The built-in controllers (the gait clock, the legs' load feedback, the ratchet
hooves) are checked from sensor values alone, without a physics world; a
controller passed in by a plugin drives the synthetic quadruped's muscles as
it says; the sensors read in a world change nothing of the run.
"""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import yaml
from pydantic import Field

pytest.importorskip("pybullet")

import morphogen
from morphogen.errors import GenomeError, PluginError
from morphogen.genome import genome_schema, load_genome
from morphogen.physics import PhysicsSettings, behave
from morphogen.physics.body import MuscleSchedule
from morphogen.physics.controller import (
    SENSORS,
    Actions,
    ControllerContext,
    ControllerKind,
    ControllerStack,
    Sensors,
    build_controllers,
    chosen_controllers,
)
from morphogen.physics.controller_settings import Clock, ControllerSettings
from morphogen.physics.gait import GaitClock
from morphogen.physics.hooves import Ratchet
from morphogen.physics.legs import find_legs
from morphogen.physics.plan import make_plan
from morphogen.physics.reflex import LoadFeedback
from morphogen.physics.sensing import BodySensing, controller_context
from morphogen.physics.testing import quadruped
from morphogen.pipeline import with_overrides
from morphogen.strict import StrictModel

ROOT = Path(__file__).resolve().parents[1]
SHOD = PhysicsSettings(horseshoe=2.0, placement="upright")
RATCHET = ControllerSettings(hooves={"kind": "ratchet", "grip": 2.0, "glide": 0.25})
FEEDBACK = ControllerSettings(legs={"kind": "load_feedback", "gain": 1.0})


def _context(settings: PhysicsSettings = SHOD, body=None, hooves: int = 4,
             controller: ControllerSettings = RATCHET) -> ControllerContext:
    body = body if body is not None else quadruped()
    return ControllerContext(body=body, settings=settings, controller=controller,
                             dt=settings.dt, weight=10.0,
                             hoof_cells=tuple(np.array([k]) for k in range(hooves)))


# --- from sensor values alone ---------------------------------------------------------

def test_the_ratchet_grips_a_hoof_sliding_backwards_and_glides_one_moving_ahead():
    ratchet = Ratchet(_context())
    mu = SHOD.hoof_friction
    speed = np.array([-0.2, 0.3, 0.0, -1e-9])
    out = ratchet.act(Sensors.given(0.5, hoof_forward_speed=speed))
    assert out.activation is None  # the ratchet drives no muscle
    assert out.hoof_friction.tolist() == pytest.approx([2.0 * mu, 0.25 * mu, 0.25 * mu,
                                                        2.0 * mu])
    with pytest.raises(KeyError, match="hoof_forward_speed"):
        ratchet.act(Sensors.given(0.5, leg_load=np.zeros(4)))


def test_a_ratchet_with_a_glide_speed_grips_a_hoof_at_rest_or_creeping_ahead():
    hooves = {"kind": "ratchet", "grip": 2.0, "glide": 0.25, "glide_above": 0.02}
    ratchet = Ratchet(_context(controller=ControllerSettings(hooves=hooves)))
    mu = SHOD.hoof_friction
    speed = np.array([-0.2, 0.0, 0.019, 0.02, 0.3])
    out = ratchet.act(Sensors.given(0.5, hoof_forward_speed=speed))
    assert out.hoof_friction.tolist() == pytest.approx([2.0 * mu, 2.0 * mu, 2.0 * mu,
                                                        0.25 * mu, 0.25 * mu])


def test_the_gait_clock_reads_every_schedule_at_the_time():
    context = _context(controller=ControllerSettings(gait={"ramp": 0.3}))
    gait = GaitClock(context)
    for t in (0.0, 0.6, 1.3, 2.9):
        out = gait.act(Sensors.given(t))
        expected = [s.activation(t, 0.3) for s in context.body.schedules]
        assert out.activation.tolist() == expected
        assert out.strength == 1.0 and out.hoof_friction is None
    assert expected != [s.activation(2.9, 0.1) for s in context.body.schedules]


def test_load_feedback_holds_a_loaded_leg_in_its_stroke_and_lets_an_unloaded_one_run():
    schedules = tuple(MuscleSchedule(1.0, 0.25, 0.3, 0.5) for _ in range(8))
    body = quadruped(schedules=schedules)
    legs = find_legs(body)
    settings = PhysicsSettings()
    context = _context(settings, body, controller=FEEDBACK)
    share = context.weight / legs.count
    free, held = LoadFeedback(context), LoadFeedback(context)
    dt = settings.dt
    # the stroke's centre, where a load of one share stops the clock
    start = float(legs.stroke_centre[0] * legs.period[0])
    free.clock[:] = start
    held.clock[:] = start
    first_free = free.act(Sensors.given(0.0, leg_load=np.zeros(4)))
    for k in range(1, 30):
        later_free = free.act(Sensors.given(k * dt, leg_load=np.zeros(4)))
        later_held = held.act(Sensors.given(k * dt, leg_load=np.full(4, share)))
    assert free.clock == pytest.approx(start + 29 * dt)
    assert held.clock == pytest.approx(np.full(4, start))
    expected = [s.activation(start + 29 * dt, FEEDBACK.gait.ramp) for s in schedules]
    assert later_free.activation == pytest.approx(expected)
    assert later_held.activation.tolist() == pytest.approx(first_free.activation.tolist())


def test_without_gain_load_feedback_is_the_open_loop_gait():
    context = _context(PhysicsSettings(), controller=ControllerSettings())
    plain, gait = LoadFeedback(context), GaitClock(context)
    for t in (0.0, 0.7, 1.9):
        sensors = Sensors.given(t)   # no load read: none given
        assert plain.act(sensors).activation.tolist() == gait.act(sensors).activation.tolist()


def test_the_genome_s_controller_section_chooses_the_built_in_controllers():
    assert chosen_controllers(ControllerSettings()) == ("gait",)
    assert chosen_controllers(FEEDBACK) == ("load_feedback",)
    assert chosen_controllers(RATCHET) == ("gait", "ratchet")
    assert chosen_controllers(RATCHET, muscles=False) == ("ratchet",)
    assert chosen_controllers(ControllerSettings(), muscles=False) == ()


def test_two_controllers_may_not_give_one_output():
    context = _context()
    stack = ControllerStack([("a", GaitClock(context)), ("b", GaitClock(context))], 8)
    with pytest.raises(ValueError, match="'a' and 'b' both give the activation"):
        stack.act(Sensors.given(0.0))
    short = ControllerStack([("short", Fixed(np.ones(3)))], 8)
    with pytest.raises(ValueError, match=r"'short': the activation must be \(8,\)"):
        short.act(Sensors.given(0.0))
    both = ControllerStack([("gait", GaitClock(context)), ("ratchet", Ratchet(context))], 8)
    out = both.act(Sensors.given(0.0, hoof_forward_speed=np.zeros(4)))
    assert out.activation is not None and out.hoof_friction is not None


def test_a_sensor_that_does_not_exist_is_refused():
    with pytest.raises(ValueError, match="unknown sensors"):
        Sensors.given(0.0, hoof_speed=[1.0])
    with pytest.raises(KeyError, match="no sensor"):
        Sensors.given(0.0).reading("toe_angle")
    assert set(SENSORS) >= {"leg_load", "leg_contact", "hoof_load", "hoof_contact",
                            "hoof_forward_speed", "muscle_strain", "joint_angle"}


# --- a controller passed in by a plugin -----------------------------------------------

class Fixed:
    """A controller holding every muscle group at one activation."""

    def __init__(self, activation: np.ndarray) -> None:
        self.activation = activation

    def act(self, sensors: Sensors) -> Actions:
        return Actions(activation=self.activation)


class FixedPlugin:
    """A physics plugin offering ``relaxed`` (activation 0) and ``tense`` (1)."""

    @morphogen.hookimpl
    def controller_kinds(self):
        return [ControllerKind("relaxed", lambda c: Fixed(np.zeros(c.groups))),
                ControllerKind("tense", lambda c: Fixed(np.ones(c.groups)))]


class Listener:
    """A physics plugin whose controller ``listen`` reads every sensor and acts on none."""

    def __init__(self) -> None:
        self.frames: list[dict[str, np.ndarray]] = []

    @morphogen.hookimpl
    def controller_kinds(self):
        outer = self

        class Listen:
            def act(self, sensors: Sensors) -> Actions:
                outer.frames.append({"time": np.array(sensors.time),
                                     **{n: sensors.reading(n).copy() for n in SENSORS}})
                return Actions()

        return [ControllerKind("listen", lambda c: Listen())]


def test_a_plugin_s_controller_drives_the_muscles_as_it_says():
    body = quadruped()
    plugin = [FixedPlugin()]
    relaxed = behave(body, "floor", seconds=0.6, seed=2, controllers=["relaxed"],
                     plugins=plugin)
    limp = behave(body, "floor", seconds=0.6, seed=2, muscles=False)
    np.testing.assert_array_equal(relaxed.com, limp.com)        # activation 0: at rest
    tense = behave(body, "floor", seconds=0.6, seed=2, controllers=["tense"], plugins=plugin)
    always_on = dataclasses.replace(body, schedules=tuple(
        dataclasses.replace(s, duty=1.0) for s in body.schedules))
    held = behave(always_on, "floor", seconds=0.6, seed=2)      # the gait's duty 1: always on
    np.testing.assert_array_equal(tense.com, held.com)          # activation 1
    assert not np.array_equal(tense.com, relaxed.com)


def test_an_unknown_controller_is_refused_before_the_run():
    with pytest.raises(ValueError, match=r"'hover': not a controller .*gait"):
        behave(quadruped(), "floor", seconds=0.1, controllers=["hover"])
    with pytest.raises(ValueError, match="named twice"):
        build_controllers(["gait", "gait"], _context())


def test_the_sensors_read_a_standing_body_and_change_nothing_of_a_run():
    body = quadruped()
    walking = behave(body, "floor", seconds=1.0, seed=1, settings=SHOD, controller=RATCHET,
                     controllers=["gait", "ratchet", "listen"], plugins=[Listener()])
    plain = behave(body, "floor", seconds=1.0, seed=1, settings=SHOD, controller=RATCHET)
    np.testing.assert_array_equal(walking.com, plain.com)   # reading is not acting
    listener, upright = Listener(), PhysicsSettings(placement="upright", horseshoe=1.0)
    standing = behave(body, "floor", seconds=1.0, seed=1, settings=upright,
                      controllers=["listen"], plugins=[listener])
    limp = behave(body, "floor", seconds=1.0, seed=1, settings=upright, muscles=False)
    np.testing.assert_array_equal(standing.com, limp.com)
    assert len(listener.frames) == round(1.0 / upright.dt)
    first, last = listener.frames[0], listener.frames[-1]
    assert first["time"] == 0.0 and not first["leg_contact"].any()  # before any step
    assert np.all(first["muscle_strain"] == 0.0)                    # every link at birth
    assert first["joint_angle"] == pytest.approx(np.zeros(4), abs=1e-6)
    assert last["leg_load"].shape == (4,) and last["leg_contact"].all()
    weight = upright.cell_mass * body.n * 9.81
    assert 0.8 * weight < last["leg_load"].sum() < 1.2 * weight   # the legs carry the body
    assert last["muscle_strain"].shape == (8,) and np.abs(last["muscle_strain"]).max() < 0.2
    assert np.isfinite(last["joint_angle"]).all() and np.abs(last["joint_angle"]).max() < 0.5
    assert last["hoof_load"].shape == (0,)   # no hoof is rigid with its leg (horseshoe 1)
    shod = Listener()
    behave(body, "floor", seconds=0.5, seed=1, settings=SHOD, controller=RATCHET,
           muscles=False, controllers=["ratchet", "listen"], plugins=[shod])
    # with horseshoes the synthetic body's feet fuse in pairs (their hooves touch): two hooves
    hooves = shod.frames[-1]
    assert hooves["hoof_load"].shape == (2,) and hooves["hoof_contact"].all()
    assert np.isfinite(hooves["hoof_forward_speed"]).all()


def test_the_joint_angle_is_a_leg_s_turn_against_the_body_about_its_lateral_axis():
    body, upright = quadruped(), PhysicsSettings(placement="upright", horseshoe=1.0)
    plan = make_plan(body, upright, dissolve_flesh=False, rng=np.random.default_rng(0))
    context = controller_context(body, plan, upright, ControllerSettings(), 9.81)
    turned: dict[int, np.ndarray] = {}

    class StillWorld:
        x, v = plan.x0, np.zeros_like(plan.x0)

        def ground_forces(self):
            return np.zeros(len(plan.bodies))

        def body_rotations(self, bodies):
            return np.array([turned.get(b, np.eye(3)) @ plan.bodies[b].rotation
                             for b in bodies])

    sensing = BodySensing(context, plan, StillWorld())
    assert sensing.frame(0.0).joint_angle == pytest.approx(np.zeros(4))
    from scipy.spatial.transform import Rotation

    legs = context.legs
    cell_leg = legs.cell_leg[plan.active]
    leg0 = max((b for b, rb in enumerate(plan.bodies) if len(rb.cells) > 1),
               key=lambda b: int((cell_leg[plan.bodies[b].cells] == 0).sum()))
    up = np.cross(plan.forward, plan.lateral)
    axis = np.cross(plan.forward, up)
    turned[leg0] = Rotation.from_rotvec(0.2 * axis).as_matrix()
    angle = sensing.frame(0.1).joint_angle
    assert angle[0] == pytest.approx(0.2) and angle[1:] == pytest.approx(np.zeros(3))
    cells = plan.bodies[leg0].cells
    foot = plan.x0[cells[np.argmin(plan.x0[cells] @ up)]]  # a positive angle: foot ahead
    centre = plan.bodies[leg0].com
    moved = centre + turned[leg0] @ (foot - centre)
    assert (moved - foot) @ plan.forward > 0


# --- the backend only applies ---------------------------------------------------------

def test_the_backend_holds_no_controller_logic():
    source = (ROOT / "morphogen" / "physics" / "bullet.py").read_text()
    names = {n.id for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Name)} | {
        n.attr for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Attribute)}
    decided = {"hoof_grip", "hoof_glide", "ratchet", "load_feedback", "schedules",
               "activation", "grip", "glide", "gain", "ramp", "forward"}
    assert not names & decided, f"bullet.py reads {sorted(names & decided)}"


# --- a controller that is a genome variant ----------------------------------------------

class SteadyLegs(StrictModel):
    """The parameters of the ``steady`` legs: every muscle group held at ``level``."""

    kind: Literal["steady"]
    level: float = Field(default=0.5, ge=0, le=1)


class SteadyPlugin:
    """An installed physics plugin whose ``steady`` legs are a variant of the genome's
    ``controller.legs``; ``built`` records the parameters each run's controller got."""

    def __init__(self) -> None:
        self.built: list[float] = []

    @morphogen.hookimpl
    def controller_kinds(self):
        def build(context):
            level = context.controller.legs.level
            self.built.append(level)
            return Fixed(np.full(context.groups, level))

        return [ControllerKind("steady", build, "every group held at one level",
                               part="legs", params=SteadyLegs)]


@pytest.fixture
def installed(monkeypatch):
    """SteadyPlugin installed (as if by the entry point group morphogen.physics)."""
    from morphogen.physics import registry

    plugin = SteadyPlugin()
    real = registry.load_entry_points
    monkeypatch.setattr(registry, "load_entry_points", lambda group: [
        *real(group), *([(plugin, "entry point test")] if group == "morphogen.physics"
                        else [])])
    registry.physics_registry.cache_clear()
    yield plugin
    registry.physics_registry.cache_clear()


def _with_legs(legs: dict) -> dict:
    genome = yaml.safe_load((ROOT / "genomes" / "quadruped.yaml").read_text())
    genome.setdefault("controller", {})["legs"] = legs
    return genome


def test_an_installed_controller_is_a_genome_variant_that_sweeps_can_vary(installed):
    data = _with_legs({"kind": "steady", "level": 0.3})
    genome = load_genome(data)
    assert genome.controller.legs.level == 0.3
    assert chosen_controllers(genome.controller) == ("steady", "ratchet")  # its hooves
    varied = load_genome(with_overrides(data, ["controller.legs.level=0.7"]))
    assert varied.controller.legs.level == 0.7
    with pytest.raises(GenomeError, match=r"controller\.legs"):
        load_genome(_with_legs({"kind": "steady", "level": 2.0}))
    schema = json.dumps(genome_schema())
    assert '"steady"' in schema
    result = behave(quadruped(), "floor", seconds=0.3, seed=2, controller=varied.controller)
    assert installed.built == [0.7]
    held = behave(quadruped(), "floor", seconds=0.3, seed=2, controllers=["steady"],
                  controller=varied.controller)
    np.testing.assert_array_equal(result.com, held.com)


def test_without_the_plugin_the_kind_is_unknown():
    with pytest.raises(GenomeError, match="steady"):
        load_genome(_with_legs({"kind": "steady"}))


@pytest.mark.parametrize("kind, message", [
    (ControllerKind("loose", lambda c: None, part="legs"), "needs part 'legs' or 'hooves'"),
    (ControllerKind("odd", lambda c: None, part="legs", params=SteadyLegs),
     r"kind: Literal\['odd'\]"),
    (ControllerKind("clock", lambda c: None, part="legs", params=Clock), "built-in kind"),
])
def test_a_variant_that_does_not_fit_is_refused(kind, message):
    from morphogen.physics.registry import PhysicsRegistry

    class Offers:
        @morphogen.hookimpl
        def controller_kinds(self):
            return [kind]

    with pytest.raises(PluginError, match=message):
        PhysicsRegistry([Offers()])
