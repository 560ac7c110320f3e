"""Numerical and material settings of the physical phase (no pybullet here)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: The most PyBullet steps per frame (a refined run stops doubling there).
MAX_SUBSTEPS = 32


class MujocoSettings(BaseModel):
    """How the MuJoCo world (``backend: mujoco``) models contacts, hinges and friction.

    The defaults make MuJoCo's soft constraints as stiff as its step allows, remove
    the creep of its soft friction and give bone the rolling friction the settings
    ask for: with them MuJoCo and PyBullet agree on who walks (ρ 0.70 of the walk
    distances over seeds 0-31, against 0.39 with MuJoCo's own soft defaults;
    ``tools/xsim_causes.py``, docs/studies.md). Each field can be set back to
    MuJoCo's own, or to PyBullet's way where the two differ, one at a time.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)

    contact_timeconst: float = Field(default=0.0025, gt=0, le=1, description="time "
        "constant of a cell's contact (MuJoCo's solref[0], s): how soft it is, the time "
        "a penetration takes to recover; MuJoCo makes it at least two of its steps "
        "(2·dt/substeps: 0.0021 s at 4 substeps); MuJoCo's own default 0.02 s")
    contact_dampratio: float = Field(default=1.0, gt=0, le=10, description="damping ratio "
        "of a cell's contact (solref[1]); 1: critically damped")
    contact_impedance: tuple[float, float, float] = Field(default=(0.99, 0.999, 0.001),
        description="MuJoCo's solimp of a cell's contact: the impedance at zero and at "
        "full penetration, in (0, 1) (nearer 1: harder), and the penetration (m) "
        "between; MuJoCo's own [0.9, 0.95, 0.001]")
    hinge_timeconst: float = Field(default=0.0025, gt=0, le=1, description="time constant "
        "of a hinge's two ball joints (their connect equalities' solref[0], s): how far "
        "and how long a pivot may come apart; MuJoCo's own default 0.02 s")
    collision_spheres: Literal["all", "pybullet"] = Field(default="all", description="all: "
        "every cell of a compound rigid body collides; pybullet: only the (at most 16) "
        "spheres PyBullet keeps of a compound shape (morphogen.physics.compound)")
    friction: Literal["per_cell", "per_body"] = Field(default="per_cell", description=(
        "per_cell: a hoof cell has hoof_friction, the other cells cell_friction; per_body: "
        "every cell of a rigid body holding a hoof cell has hoof_friction, as PyBullet's "
        "one friction per body"))
    rolling_friction: bool = Field(default=True, description="bone bodies resist rolling "
        "and spinning on the ground with bone_rolling_friction (contacts of six "
        "dimensions, as PyBullet's rolling and spinning friction); false: three "
        "(sliding friction only, MuJoCo's default)")
    noslip_iterations: int = Field(default=10, ge=0, le=100, description="MuJoCo's noslip "
        "solver iterations after each step (they remove the slip its soft friction "
        "allows); 0: none, MuJoCo's default")

    @model_validator(mode="after")
    def _impedance_in_range(self) -> MujocoSettings:
        dmin, dmax, width = self.contact_impedance
        if not (0 < dmin < 1 and 0 < dmax < 1 and width > 0):
            raise ValueError(f"contact_impedance {list(self.contact_impedance)}: expected "
                             "[dmin, dmax, width] with dmin and dmax in (0, 1), width > 0 m")
        return self


class PhysicsSettings(BaseModel):
    """How a body is turned into a PyBullet world and stepped.

    Units: metres, kilograms, seconds. Stiffnesses are per link (N/m),
    damping coefficients act on the relative velocity along a link (N·s/m).
    The elastic links (flesh, muscle, hoof) are springs computed with numpy
    and applied as forces every step (explicit, so ``k·dt²/m`` must stay
    small: raise ``substeps`` for stiffer springs); bone is rigid, and joints
    are stiff springs between two parts' skeletons.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)

    backend: Literal["constraints", "softbody", "mujoco"] = Field(default="constraints",
        description="constraints: every connected bone component is one compound rigid "
        "body (bone exactly rigid), other cells are spheres, joints are point-to-point "
        "constraints; softbody: every cell its own sphere, bone links FIXED constraints "
        "(bone slightly elastic, slower); both in PyBullet. mujoco: the constraints body "
        "in MuJoCo (morphogen[mujoco]): its MJCF, the elastic links' forces applied each "
        "step as in PyBullet (physics.mujoco: its contact and friction model)")
    joints: Literal["spring", "hinge", "spring_hinge"] = Field(default="spring_hinge",
        description="the articulations between two parts' skeletons (a limb at the "
        "body): spring: their joint links are stiff springs (joint_stiffness), which "
        "bend every way; hinge: two ball joints on the body's W-E axis through the "
        "articulation (PyBullet constraints, solved implicitly), so a limb swings fore "
        "and aft only and cannot splay, held up by its muscles alone; spring_hinge: both, "
        "the springs resisting the swing and the ball joints the splay and twist (the "
        "legs cannot do the splits)")
    placement: Literal["upright", "stable", "tall"] = Field(default="stable",
        description="upright: the body as turned (its lowest cell on the floor); stable: "
        "set down on the stable face of its convex hull closest to upright (see "
        "morphogen.physics.placement), so a creature with uneven limbs does not start by "
        "toppling; tall: the stable face farthest below the centre of mass")
    dt: float = Field(default=1 / 240, gt=0, le=0.05, description="time step of a frame, s")
    substeps: int = Field(default=4, ge=1, le=MAX_SUBSTEPS, description="PyBullet steps (and "
                          "spring evaluations) per frame; the PyBullet step is dt/substeps")
    exact_reads: bool = Field(default=False, description="keep every cell in PyBullet at "
        "every step (the reference); by default a cell that cannot touch a world body in "
        "the next step is advanced here exactly as PyBullet would (free flight under "
        "gravity and its springs) and parked outside PyBullet until it comes near the "
        "world again (tools/bench_physics.py measures both)")
    contact_threshold: float = Field(default=0.02, gt=0, description="PyBullet's contact "
        "breaking threshold, m: contact points are kept while the surfaces are closer")
    solver_iterations: int = Field(default=10, ge=1, le=500, description="constraint solver "
                                   "iterations per PyBullet step (joints, contacts)")
    cell_size: float = Field(default=0.05, gt=0, description="metres per development length unit")
    cell_radius: float = Field(default=0.5, gt=0, le=1.0, description="collision sphere radius of "
                               "a cell, development units")
    cell_mass: float = Field(default=0.03, gt=0, description="mass of one cell, kg")
    flesh_stiffness: float = Field(default=1200.0, ge=0, description="spring constant of a flesh "
                                   "link, N/m")
    flesh_damping: float = Field(default=1.0, ge=0, description="damping of a flesh link, N·s/m")
    muscle_stiffness: float = Field(default=20000.0, ge=0, description="spring constant of "
                                    "a muscle link (its strength: force = k·amplitude·L0), N/m")
    muscle_damping: float = Field(default=1.0, ge=0, description="damping of a muscle link, N·s/m")
    hoof_stiffness: float = Field(default=2500.0, ge=0,
        description="spring constant of a hoof link "
                                  "(hardened feet), N/m")
    hoof_damping: float = Field(default=1.0, ge=0, description="damping of a hoof link, N·s/m")
    joint_stiffness: float = Field(default=8000.0, ge=0, description="spring constant of a joint "
                                   "link (between the skeletons of two parts: the hip), "
                                   "N/m; the joint's bending stiffness comes from its links "
                                   "spread over the contact patch")
    joint_damping: float = Field(default=10.0, ge=0, description="damping of a joint link, N·s/m")
    hinge_max_force: float = Field(default=1e4, gt=0, description="largest force a ball joint "
                                   "of a hinge applies, N")
    cell_friction: float = Field(default=0.8, ge=0, description="lateral friction of a cell sphere "
                                 "(combined with the surface's by multiplication)")
    hoof_friction: float = Field(default=1.2, ge=0, description="lateral friction of hoof cells")
    horseshoe: float = Field(default=2.0, ge=1.0, le=3.0, description="collision radius "
        "of a hoof cell, in cell radii: above 1 every foot rests on wider, harder "
        "'saucers' (the paper's horseshoes; a hoof cell does not roll, so a wider one is "
        "a wider contact); its friction is hoof_friction")
    bone_rolling_friction: float = Field(default=0.05, ge=0, description="rolling and spinning "
                                         "friction of bone bodies, m: a bone end touching the "
                                         "floor resists tipping like a flat foot of about this "
                                         "half-width (a point foot under a hinged leg would "
                                         "let the skeleton fold like a parallelogram)")
    linear_damping: float = Field(default=0.1, ge=0, le=1, description="PyBullet linear damping of "
                                  "every cell body (air drag, fraction per second)")
    angular_damping: float = Field(default=0.1, ge=0, le=1, description="PyBullet angular damping")
    gravity_ramp: float = Field(default=0.5, ge=0,
        description="gravity grows smoothly from 0 to its "
                                "full value over this many seconds at the start, so the "
                                "soft body settles instead of being dropped, s")
    jitter: float = Field(default=1e-4, ge=0, description="standard deviation of the seeded random "
                          "displacement of every cell at the start, development units")
    sample_dt: float = Field(default=1 / 60, gt=0, description="interval of the recorded samples "
                             "(times, com, kinetic energy), s; rounded to whole frames")
    footprint_dt: float = Field(default=0.05, gt=0, description="interval at which floor contacts "
                                "are collected as footprints, s")
    mujoco: MujocoSettings = Field(default_factory=MujocoSettings, description="the "
        "MuJoCo world's contact, hinge and friction model (backend: mujoco only)")
    explosion_speed: float = Field(default=50.0, gt=0, description="a cell faster than this (m/s) "
                                   "flags nan_or_explosion and ends the run")
    refine: int = Field(default=2, ge=0, le=5, description="times a run that blows up "
        "(nan_or_explosion) is run again from the start with twice the substeps (the "
        "PyBullet step halved), at most 32 substeps; the metrics record the substeps used "
        "and each attempt refused (refined); 0: never, the blow-up is the result")
