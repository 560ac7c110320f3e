"""The paper's Fig. 6 sweep: body size x limb size of the quadruped on the stairs, 16 seeds.

    .venv/bin/python tools/fig6_sweep.py --out out/fig6                 # 5 x 5 x 16 = 400
    .venv/bin/python tools/fig6_sweep.py --out out/fig6 --resume        # after a kill
    .venv/bin/python tools/fig6_sweep.py --print                        # the command only

It runs ``morphogen sweep genomes/quadruped.yaml`` with

- body size: ``development.modules.body.behaviours.gradients.g_max`` = 4, 5, 6, 7, 8
  (the quadruped's is 6);
- limb size: both limb modules' ``g_max`` tied and equal, as in the quadruped
  (12): 6, 8, 10, 12, 14 (the paper varies one limb g_max, optimum near 12);
- task ``stairs`` (the paper's challenge), fitness ``straightness``, 16 seeds
  (0-15) per pair, ``--seconds`` of physics (default 10).

Extra options (``--seconds``, ``--workers``, ``--scheduler``, ``--resume``,
``--repeats``, ``--quiet``, ``--no-fork``) are passed on. The limb sizes of one
body size and seed share their growth up to the legs' founding (``morphogen
sweep`` forks them). ``tools/fig6_report.py DIR`` makes the heat maps, line
plots and statistics of the results.
"""

from __future__ import annotations

import shlex
import sys

BODY = "development.modules.body.behaviours.gradients.g_max=4,5,6,7,8"
LIMBS = ("development.modules.short_limb.behaviours.gradients.g_max+"
         "development.modules.long_limb.behaviours.gradients.g_max=6,8,10,12,14")


def command(extra: list[str]) -> list[str]:
    """The ``morphogen sweep`` argument list of the Fig. 6 sweep."""
    args = ["sweep", "genomes/quadruped.yaml", "--vary", BODY, "--vary", LIMBS,
            "--task", "stairs", "--fitness", "straightness"]
    if "--repeats" not in extra:
        args += ["--repeats", "16"]
    if "--out" not in extra:
        args += ["--out", "out/fig6"]
    return args + extra


def main(argv: list[str] | None = None) -> int:
    extra = list(sys.argv[1:] if argv is None else argv)
    if "--print" in extra:
        extra.remove("--print")
        print(".venv/bin/morphogen " + shlex.join(command(extra)))
        return 0
    from morphogen.cli import main as cli

    return cli(command(extra))


if __name__ == "__main__":
    sys.exit(main())
