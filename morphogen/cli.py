"""The ``morphogen`` command.

Exit status: 0 on success, 2 on bad input (genome, arguments, plugin), 1 on a
numerical failure of the run. Errors are one paragraph on stderr, never a
traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from morphogen.errors import GenomeError, MorphogenError, PluginError, SimulationError

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # exit 2 with a short usage line
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"morphogen: error: {message}\n")


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("expected an integer >= 1, got 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="morphogen", description="Grow multicellular creatures from a "
                     "genome by local rules.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="develop a genome and write the embryo")
    run.add_argument("genome", help="genome YAML file")
    run.add_argument("--seed", type=_non_negative_int, default=0, help="random seed (default 0)")
    run.add_argument("--steps", type=_positive_int, default=None,
                     help="override run.max_steps")
    run.add_argument("--out", type=Path, default=None,
                     help="directory for embryo.npz and summary.json")
    run.add_argument("--profile", action="store_true", help="print time per stage")
    run.add_argument("--quiet", action="store_true", help="no progress line")

    val = sub.add_parser("validate", help="check genome files; exit 2 if any is bad")
    val.add_argument("genomes", nargs="+", help="genome YAML files")

    sch = sub.add_parser("schema", help="print the JSON Schema of genome files")
    sch.add_argument("--out", type=Path, default=None, help="write to this file instead")

    sub.add_parser("plugins", help="list plugins, their hooks and parameters")
    return parser


def _cmd_run(args: argparse.Namespace) -> int:
    from morphogen.progress import StepProgress
    from morphogen.scheduler import Simulation

    sim = Simulation(Path(args.genome), seed=args.seed)
    progress = None if args.quiet else StepProgress(sim, args.steps)
    try:
        embryo = sim.run(args.steps, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    summary = embryo.summary()
    lines = [
        f"genome      {summary['genome'] or args.genome}  (seed {args.seed})",
        f"cells       {summary['n_cells']}  links {summary['n_links']}  "
        f"dimensions {summary['dimensions']}",
        f"steps       {summary['steps']}  stopped: {summary['stop_reason']}",
        f"links       mean length {summary['mean_link_length']:.4f}  "
        f"min {summary['min_link_length']:.4f}" if summary["n_links"] else "links       none",
        f"extent      {' x '.join(f'{v:.2f}' for v in summary['extent'])}",
        f"energy      {summary['energy']:.6g}" if summary["energy"] is not None else "",
        f"types       {json.dumps(summary['cell_types'])}",
        f"modules     {json.dumps(summary['modules'])}",
        f"time        {sum(embryo.timings.values()):.3f} s",
    ]
    if args.profile:
        total = sum(embryo.timings.values()) or 1.0
        lines.append("profile     stage          seconds   share")
        for stage, seconds in embryo.timings.items():
            lines.append(f"            {stage:<12} {seconds:9.4f}  {100 * seconds / total:5.1f}%")
    if args.out is not None:
        files = embryo.save(args.out)
        lines.append(f"wrote       {files['npz']}  {files['summary']}")
    print("\n".join(line for line in lines if line))
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from morphogen.genome import load_genome
    from morphogen.registry import PluginRegistry

    registry = PluginRegistry()
    bad = 0
    for path in args.genomes:
        try:
            load_genome(Path(path), registry=registry)
        except GenomeError as exc:
            bad += 1
            print(str(exc), file=sys.stderr)
        else:
            print(f"{path}: ok")
    return EXIT_BAD_INPUT if bad else 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from morphogen.genome import genome_schema

    text = json.dumps(genome_schema(), indent=2) + "\n"
    if args.out is not None:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_plugins(args: argparse.Namespace) -> int:
    from morphogen.registry import PluginRegistry, new_manager

    registry = PluginRegistry()
    for entry in registry:
        b = entry.behaviour
        pm = new_manager()
        pm.register(entry.plugin)
        hooks = sorted(h.name for h in pm.get_hookcallers(entry.plugin) or []
                       if h.name != "declare_behaviour")
        where = "genome: plugins." if b.scope == "genome" else "module: behaviours."
        state = "always on" if b.default else "enable in genome"
        print(f"{b.name}  [{entry.origin}; {state}; {where}{b.name}]")
        if b.description:
            print(f"    {b.description}")
        print(f"    hooks: {', '.join(hooks) or '-'}")
        if b.params is not None and b.params.model_fields:
            for fname, f in b.params.model_fields.items():
                default = ("" if f.is_required()
                           else f" = {f.get_default(call_default_factory=True)!r}")
                print(f"    param {fname}{default}: {f.description or ''}")
        for col in b.columns:
            dtype = np.dtype(col.dtype).name
            print(f"    column {col.name} ({dtype}, inherit {col.inherit})")
    return 0


COMMANDS = {"run": _cmd_run, "validate": _cmd_validate, "schema": _cmd_schema,
            "plugins": _cmd_plugins}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``morphogen`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (GenomeError, PluginError) as exc:
        print(f"morphogen {args.command}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        print(f"morphogen {args.command}: unstable run: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except MorphogenError as exc:
        print(f"morphogen {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("morphogen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
