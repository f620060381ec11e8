"""``ptmocap layout check``: asymmetry analysis of a body model (Kurihara et al. 2002, sec. 3.2)."""

from __future__ import annotations

import argparse

__all__ = ["register", "run_check"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("layout", help="marker layout analysis")
    lsub = p.add_subparsers(dest="layout_command", metavar="SUBCOMMAND")
    c = lsub.add_parser("check", help="congruent/mirror parts, symmetries, isosceles triangles, expected candidates",
                        description=__import__("ptmocap.layout", fromlist=["x"]).__doc__,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("model", nargs="?", help="body model YAML")
    c.add_argument("--poses", type=int, default=100, help="random poses for the candidate counts (default 100)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--paper", action="store_true",
                   help="analyse the paper's two 20-marker layouts instead (congruent vs asymmetric tetrahedra)")
    c.set_defaults(func=run_check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_check(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..label import BodyModel
    from ..layout import check_layout, paper_layouts

    if args.paper:
        models = paper_layouts(args.seed)
    elif args.model:
        models = {args.model: BodyModel.load(args.model)}
    else:
        raise ConfigError("model", "give a body model YAML or --paper")
    for title, model in models.items():
        print(f"== {title}: {model}")
        print(check_layout(model, poses=args.poses, seed=args.seed).format())
    return 0
