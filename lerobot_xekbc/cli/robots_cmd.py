"""``xekbc robots``: list the bundled robot cards."""

from __future__ import annotations

import argparse
import json


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "robots", help="list the robot cards", description="List the bundled robot cards."
    )
    parser.add_argument("--json", action="store_true", help="print one JSON list")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_xekbc.kinematics import list_cards

    cards = list_cards()
    rows = [
        {
            "name": card.name,
            "kind": card.kind,
            "title": card.title,
            "dof": card.model.dof,
            "urdf": str(card.urdf),
            "base_link": card.base_link,
            "tip_link": card.tip_link,
        }
        for card in cards
    ]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(row["name"]) for row in rows)
    for row in rows:
        print(
            f"{row['name']:<{width}}  {row['kind']:<5}  {row['dof']} DoF  {row['base_link']} -> {row['tip_link']:<12}  {row['title']}"
        )
    return 0
