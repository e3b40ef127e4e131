"""Write a gait's mirror image (left and right swapped, evogait.gait.mirror) as a gait file,
or with --time-reversed the gait played backwards in time (its table reversed).

The built-in `side-left` is the mirror image of the built-in `side-right` (the repertoire's
own side-left cells survived 88 of 100 variants); the model is mirror-symmetric, so the
nominal robot plays the mirror image to the same numbers with dy and heading negated.
  python experiments/mirror_gait.py side-right --out runs/steering/side-left-mirrored.json
A seed of experiments/repertoire_backward.toml is `fast` played backwards:
  python experiments/mirror_gait.py fast --time-reversed --out runs/stock/fast-reversed.json
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from importlib import resources
from pathlib import Path

from evogait.atomic import atomic_write_json
from evogait.gait import BUILTIN_GAITS, gait_to_dict, load_gait
from evogait.gait.mirror import mirrored


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", help="built-in name or gait file")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--time-reversed", action="store_true", help="reverse, not mirror")
    args = parser.parse_args(argv)
    if args.gait in BUILTIN_GAITS:
        ref = resources.files("evogait.gait").joinpath(f"data/{args.gait}.json")
        source_meta = json.loads(ref.read_text()).get("meta", {}) if ref.is_file() else {}
    else:
        source_meta = json.loads(Path(args.gait).read_text()).get("meta", {})
    how = "time_reversed_of" if args.time_reversed else "mirror_of"
    flag = " --time-reversed" if args.time_reversed else ""
    meta = {
        how: args.gait,
        f"{how}_meta": source_meta,
        "made_by": f"python experiments/mirror_gait.py {args.gait}{flag} --out {args.out}",
    }
    if args.time_reversed:
        table = load_gait(args.gait).to_matrix(64)
        gait, suffix = replace(table, table=table.table[:, ::-1].copy()), "reversed"
    else:
        gait, suffix = mirrored(load_gait(args.gait)), "mirrored"
    atomic_write_json(args.out, gait_to_dict(gait, name=f"{args.gait}-{suffix}", meta=meta))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
