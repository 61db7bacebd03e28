"""`planbench generate KIND -o DIR`: write a generated map family as Moving AI .map + .scen files to share it."""
from __future__ import annotations

from planbench.generate.family import DEFAULT_PROBLEMS, KINDS


def _cmd_generate(args) -> int:
    from planbench.errors import SpecError
    from planbench.generate import Family, write_family

    shape_key, _, _, default = KINDS[args.kind]
    given = {k: getattr(args, k) for k in ("density", "corridor", "room") if getattr(args, k) is not None}
    wrong = sorted(set(given) - {shape_key})
    if wrong:
        raise SpecError(f"--{wrong[0]} shapes another family; {args.kind} maps take --{shape_key}")
    name = args.name if args.name is not None else f"{args.kind}-{args.size[0]}x{args.size[1]}"
    fam = Family(args.kind, name, args.size[0], args.size[1], given.get(shape_key, default), args.count, args.problems,
                 args.seed, args.corner)
    files = write_family(fam, args.output, force=args.force)
    maps = sum(f.suffix == ".map" for f in files)
    print(f"{maps} {args.kind} map{'s' if maps != 1 else ''} with {args.problems} problem{'s' if args.problems != 1 else ''} "
          f"each written to {args.output}/ "
          f"({name}-0.map ... and .scen files; keys in {name}.family.toml)")
    return 0


def add_command(sub) -> None:
    from planbench.cli.args import run_seed

    s = sub.add_parser("generate", help="write a generated map family (random, maze, rooms) as Moving AI .map + .scen files")
    s.add_argument("kind", choices=tuple(KINDS))
    s.add_argument("-o", "--output", required=True, help="folder for NAME-i.map, NAME-i.scen and NAME.family.toml")
    s.add_argument("--name", help="family name (default KIND-WxH); map i is NAME-i")
    s.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), default=(32, 32), help="map size in cells (default 32 32)")
    s.add_argument("--density", type=float, help=f"random: obstacle share (default {KINDS['random'][3]:g})")
    s.add_argument("--corridor", type=int, help=f"maze: corridor width in cells (default {KINDS['maze'][3]:g})")
    s.add_argument("--room", type=int, help=f"rooms: room size in cells (default {KINDS['rooms'][3]:g})")
    s.add_argument("--count", type=int, default=1, help="maps (default 1)")
    s.add_argument("--problems", type=int, default=DEFAULT_PROBLEMS,
                   help=f"start/goal pairs per map, spread over length buckets (default {DEFAULT_PROBLEMS})")
    s.add_argument("--seed", type=run_seed, default=0, help="family seed, 0..2**63-1 (default 0)")
    s.add_argument("--corner", choices=("no-cut", "cut"), default="no-cut", help="corner rule the problems are connected under")
    s.add_argument("--force", action="store_true", help="replace files of the same names in the folder")
    s.set_defaults(func=_cmd_generate)
