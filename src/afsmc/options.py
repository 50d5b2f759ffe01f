"""Command-line options several commands share. Imports nothing heavy: ``afsmc --help``
builds every subcommand's parser from these."""
from __future__ import annotations

import argparse
import textwrap

GAINS_HELP = ("a gains overlay ([controllers.NAME] tables, e.g. a tuning's best.toml): each "
              "replaces the scenario's table of that type, and its [controller] when of a type "
              "the file holds")


def add_command(sub, name: str, help_: str, description: str, func, epilog: str):
    """A subcommand parser of ``sub`` with its description filled to 92 columns, the epilog
    and ``func`` as the function the command runs."""
    p = sub.add_parser(name, help=help_, description=textwrap.fill(description, 92),
                       epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=func)
    return p


def add_out_options(parser, default: str) -> None:
    """``--out DIR`` (written completely or not at all) and ``--overwrite``."""
    parser.add_argument("--out", default=default,
                        help=f"output folder (default: {default}); written completely or not "
                             "at all")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace --out when it holds the output of another afsmc command "
                             "(a previous output of the same command is always replaced; a "
                             "folder afsmc did not write, the home folder or a root never is)")


def add_gains_option(parser) -> None:
    """``--gains FILE`` (read by :func:`afsmc.scenario.gains.gains_option`)."""
    parser.add_argument("--gains", default=None, metavar="FILE", help=GAINS_HELP)


#: Formats of the time series ``afsmc simulate --timeseries`` writes (the first: the default).
TIMESERIES_FORMATS = ("csv", "parquet")

#: The default prefix of the names and files of generated C (``afsmc export c --prefix``).
C_PREFIX = "depth_controller"
