"""``ptmocap config show``: the effective studio configuration, every default included.

The output is YAML that loads back to the same configuration (``--config`` it). The stages'
sections (``extract``, ``reconstruct``, ``label``, ``stream``) are the C++ options structs; each
of their keys carries the field's docstring from its binding as a comment.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register", "run_show", "format_config"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="the studio configuration")
    csub = p.add_subparsers(dest="config_command", metavar="SUBCOMMAND")
    s = csub.add_parser(
        "show",
        help="print the effective configuration with every default (YAML)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("--config", help="studio YAML (default: the packaged six-camera studio)")
    s.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        dest="set_values",
        help="override a key as ptmocap-studio --set does (repeatable)",
    )
    s.set_defaults(func=run_show)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _scalar(v: Any) -> str:
    import yaml

    text = yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()
    return text[:-4].rstrip() if text.endswith("\n...") else text


def format_config(cfg: Any) -> str:
    """The configuration as commented YAML (loadable back)."""
    import yaml

    from ..config import BOUND_SECTIONS

    data = cfg.to_dict()
    lines = [
        "# ptmocap effective studio configuration" + (f" (from {cfg.source})" if cfg.source else "")
    ]
    for key, value in data.items():
        if key in BOUND_SECTIONS:
            struct = getattr(cfg, key)
            docs = type(struct).fields()
            lines.append(f"{key}:  # {type(struct).__name__}")
            for name, v in value.items():
                lines.append(f"  {name}: {_scalar(v)}  # {docs[name]}")
        else:
            lines.append(
                yaml.safe_dump(
                    {key: value}, sort_keys=False, default_flow_style=None, width=100
                ).rstrip()
            )
    return "\n".join(lines) + "\n"


def run_show(args: argparse.Namespace) -> int:
    from ..config import load_studio_config
    from ..studio_app import _set_option

    overrides = []
    for text in args.set_values:
        try:
            key, value = _set_option(text)
        except argparse.ArgumentTypeError as e:
            from ..errors import ConfigError

            raise ConfigError("--set", str(e)) from None
        overrides.append((key, value, "--set"))
    print(format_config(load_studio_config(args.config, overrides)), end="")
    return 0
