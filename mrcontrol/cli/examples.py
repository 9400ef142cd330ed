"""``mrcontrol examples DIR``: the package's model library copied out for a user to edit (mrcontrol.library)."""

from __future__ import annotations

from . import print_json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "examples", help="copy the built-in design and model files and records into a folder",
        description="The design files, vehicle and damper files and measured records the package carries (each "
                    "command also takes them by name: 'mrcontrol report stutz2011 --out report') are copied into "
                    "DIR, a new or empty folder, whole or not at all, their relative paths kept, to edit and run "
                    "('mrcontrol simulate DIR/designs/controllers_quarter.toml'). Without DIR: the built-in names.")
    parser.add_argument("out", nargs="?", metavar="DIR", help="the folder to write (new, or empty)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.set_defaults(run=run)


def run(args) -> int:
    from .. import library

    collections = {"designs": library.designs, "models": library.models, "dampers": library.dampers,
                   "records": library.records}
    if args.out is None:
        names = {key: collection.names() for key, collection in collections.items()}
        if args.json:
            print_json(names)
        else:
            print("\n".join(f"{key:<8} {', '.join(found)}" for key, found in names.items()))
        return 0
    written = library.copy_examples(args.out)
    if args.json:
        print_json({"folder": str(args.out), "files": [str(path) for path in written]})
    else:
        print(f"wrote {len(written)} files into {args.out}: designs/, models/, data/ "
              f"(mrcontrol simulate {args.out}/designs/controllers_quarter.toml)")
    return 0
