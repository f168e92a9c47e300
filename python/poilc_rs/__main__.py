"""The ``poilc-rs`` command (also ``python -m poilc_rs``).

Subcommands:
    reproduce   rerun the paper's section 5 and write results.json, REPORT.md and figures
                (see :mod:`poilc_rs.reproduce`).
"""

from __future__ import annotations

import argparse
from typing import Optional, Sequence

from poilc_rs import reproduce


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="poilc-rs", description="Parameter-optimal iterative learning control on lifted linear systems."
    )
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    reproduce_parser = subcommands.add_parser(
        "reproduce",
        help="rerun the paper's section 5 (supercavitating vehicle) and report which claims hold",
        description=(reproduce.__doc__ or "").strip().splitlines()[0],
    )
    reproduce.add_arguments(reproduce_parser)
    reproduce_parser.set_defaults(handler=reproduce.command, subparser=reproduce_parser)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``poilc-rs`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.handler(args, args.subparser))


if __name__ == "__main__":
    raise SystemExit(main())
