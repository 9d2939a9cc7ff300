"""The ``xekbc`` command: one subcommand per pipeline stage, plus the demo that chains them."""

from __future__ import annotations

import argparse
import logging
import sys
import warnings
from collections.abc import Sequence

from lerobot_xekbc import __version__
from lerobot_xekbc.cli import (
    build_dataset_cmd,
    demo_cmd,
    demo_info_cmd,
    gap_cmd,
    joint_matrix_cmd,
    make_demo_cmd,
    place_robot_cmd,
    push_demo_cmd,
    retarget_cmd,
    robots_cmd,
    sim_eval_cmd,
    train_config_cmd,
    triangulate_cmd,
)
from lerobot_xekbc.errors import XekbcError

COMMANDS = (
    demo_cmd,
    robots_cmd,
    joint_matrix_cmd,
    make_demo_cmd,
    triangulate_cmd,
    demo_info_cmd,
    retarget_cmd,
    build_dataset_cmd,
    gap_cmd,
    push_demo_cmd,
    train_config_cmd,
    sim_eval_cmd,
    place_robot_cmd,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="xekbc",
        description="Cross-embodiment kinematic behavioral cloning: human demonstrations to robot datasets and policies.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(subparsers)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    print(f"warning: {message}", file=sys.stderr)


def describe_os_error(error: OSError) -> str:
    """'PATH: reason' (or 'PATH -> PATH2: reason') of a failed file-system call."""
    reason = error.strerror or str(error)
    if error.filename is not None and error.filename2 is not None:
        return f"{error.filename} -> {error.filename2}: {reason}"
    if error.filename is not None:
        return f"{error.filename}: {reason}"
    return reason


def main(argv: Sequence[str] | None = None) -> int:
    """Run one subcommand; input errors and failed file-system calls (read-only or full disk, no
    permission, a file where a folder is needed) print one line on stderr and exit with status 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # Our datasets hold no video; LeRobot's warning that its video decoder cannot load is noise here.
    logging.getLogger("lerobot.utils.import_utils").setLevel(logging.ERROR)
    warnings.showwarning = _show_warning
    try:
        return int(args.run(args) or 0)
    except XekbcError as err:
        print(f"xekbc {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # outputs are staged, so nothing half-written is left behind
        print(f"xekbc {args.command}: error: {describe_os_error(err)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"xekbc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
