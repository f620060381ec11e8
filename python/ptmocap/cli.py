"""The ``ptmocap`` command line. Sub-commands live in :mod:`ptmocap.commands`: every module there
defines ``register(subparsers)`` and is discovered automatically."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Optional, Sequence

from .errors import PtmocapError

__all__ = ["main", "build_parser", "EXIT_ERROR"]

# Exit status of a command that failed on its input (a bad or missing file, value or folder:
# one line ``ptmocap <cmd>: error: ...``); argparse's usage errors exit 2.
EXIT_ERROR = 1


def build_parser() -> argparse.ArgumentParser:
    from . import __version__, commands

    parser = argparse.ArgumentParser(
        prog="ptmocap", description="Realtime optical motion capture with pan-tilt cameras.")
    parser.add_argument("--version", action="version", version=f"ptmocap {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    name = " ".join([args.command] + [v for k, v in sorted(vars(args).items())
                                      if k.endswith("_command") and isinstance(v, str)])
    try:
        return int(args.func(args) or 0)
    except PtmocapError as e:
        print(f"ptmocap {name}: error: {e}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as e:  # a file the command reads or writes: its name and the reason
        where = e.filename if e.filename is not None else ""
        why = e.strerror or str(e)
        print(f"ptmocap {name}: error: {where}{': ' if where else ''}{why}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ptmocap {name}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
