"""Write or check the golden digests of tests/golden/ (morphogen/golden.py).

    .venv/bin/python tools/golden.py            # check: exit 1 and what changed, if anything
    .venv/bin/python tools/golden.py --update   # grow everything again and store it
    .venv/bin/python tools/golden.py --v1 --update   # the migrated version-1 genomes' "now"

A commit that changes an embryo or the quadruped's walk runs ``--update`` and
says in its message why the digests changed. ``--v1`` grows the version-1
genomes of ``tests/data/v1``, migrated, and stores their digest (and the
quadrupeds' 2 s walks) under ``now`` in ``tests/golden/v1_genomes.json``, beside
the reference fdacf7d's code grew from the version-1 files (whose cell counts
and types tests/test_migrate.py still checks).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from morphogen import golden  # noqa: E402
from morphogen.shipped import shipped_genomes  # noqa: E402

FOLDER = ROOT / "tests" / "golden"


def one(job: tuple[str, Path, int]) -> tuple[str, int, dict[str, Any], dict[str, Any] | None]:
    name, path, seed = job
    embryo = golden.grow(path, seed)
    walk = golden.behaviour_entry(embryo) if name == golden.BEHAVIOUR_GENOME else None
    return name, seed, golden.embryo_entry(embryo), walk


V1_FILE = "v1_genomes.json"


def one_v1(job: tuple[Path, bool]) -> tuple[str, dict[str, Any]]:
    """A version-1 genome file migrated and grown at seed 0: its digest (and, with
    ``job[1]``, its walk)."""
    import yaml

    from morphogen.migrate import migrate

    path, walks = job
    embryo = golden.grow(migrate(yaml.safe_load(path.read_text()), where=str(path)), 0)
    now: dict[str, Any] = {"digest": golden.embryo_entry(embryo)["digest"]}
    if walks:
        now["behaviour"] = golden.behaviour_entry(embryo)
    return path.stem, now


def v1_main(update: bool, jobs: int) -> int:
    """``--v1``: check (or with ``update`` store) the migrated version-1 genomes' "now"."""
    stored = golden.read(FOLDER, V1_FILE)
    paths = sorted((ROOT / "tests" / "data" / "v1").glob("*.yaml"))
    with ProcessPoolExecutor(jobs) as pool:
        grown = dict(pool.map(one_v1, [(p, "behaviour" in stored[p.stem]["0"]) for p in paths]))
    if update:
        for stem, now in grown.items():
            stored[stem]["0"]["now"] = now
        print(f"wrote {golden.write(FOLDER, V1_FILE, stored)}")
        return 0
    changed = [stem for stem, now in grown.items() if stored[stem]["0"].get("now") != now]
    print("\n".join(f"{stem}: changed" for stem in changed) if changed
          else f"unchanged: {len(grown)} version-1 genomes")
    return 1 if changed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--update", action="store_true", help="store what grows now")
    parser.add_argument("--v1", action="store_true",
                        help="the migrated version-1 genomes of tests/data/v1 instead")
    parser.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args(argv)
    if args.v1:
        return v1_main(args.update, args.jobs)
    jobs = [(g.name, g.path, s) for g in shipped_genomes() for s in golden.SEEDS]
    embryos: dict[str, dict[str, Any]] = {}
    walks: dict[str, Any] = {}
    with ProcessPoolExecutor(args.jobs) as pool:
        for name, seed, entry, walk in pool.map(one, jobs):
            embryos.setdefault(name, {})[str(seed)] = entry
            if walk is not None:
                walks[str(seed)] = walk
    if args.update:
        for file, content in ((golden.EMBRYOS_FILE, embryos), (golden.BEHAVIOUR_FILE, walks)):
            print(f"wrote {golden.write(FOLDER, file, content)}")
        return 0
    stored_embryos = golden.read(FOLDER, golden.EMBRYOS_FILE)
    stored_walks = golden.read(FOLDER, golden.BEHAVIOUR_FILE)
    changed = [f"{name} seed {seed}: {how}" for name, seeds in embryos.items()
               for seed, entry in seeds.items()
               if (how := golden.embryo_difference(stored_embryos.get(name, {}).get(seed, {}),
                                                   entry))]
    changed += [f"{golden.BEHAVIOUR_GENOME} walk seed {seed}: {how}"
                for seed, walk in walks.items()
                if (how := golden.behaviour_difference(stored_walks.get(seed, {}), walk))]
    print("\n".join(changed) if changed else f"unchanged: {len(jobs)} embryos, "
          f"{len(walks)} walks")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
