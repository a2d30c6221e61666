"""``dualsim-model``: write the NAO world as URDF (PyBullet) or MJCF (MuJoCo)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from models.robot.body import World
from models.robot.mjcf import mjcf
from models.robot.urdf import world_urdfs
from runtime.cli import fail


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-model",
        description=(
            "Write the simulation model dualsim uses: the NAO H25 (published masses, CoMs, "
            "inertias, joint limits; primitive collision shapes), the RoboCup SPL ball and "
            "the ground. MJCF holds the whole world with the StandInit start pose as keyframe "
            "'start'; URDF holds one part per file (choose it with --part)."
        ),
    )
    parser.add_argument("--format", choices=("urdf", "mjcf"), required=True, help="file format")
    parser.add_argument(
        "--part",
        choices=("robot", "ball", "ground"),
        default="robot",
        help="URDF only: which part of the world (default: robot)",
    )
    parser.add_argument("--out", type=Path, help="output file (default: standard output)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    world = World()
    text = (
        mjcf(world, world.start_pose()) if args.format == "mjcf" else world_urdfs(world)[args.part]
    )
    if args.out is None:
        sys.stdout.write(text)
        return 0
    try:
        args.out.write_text(text, "utf-8")
    except OSError as exc:
        return fail("dualsim-model", f"cannot write {args.out}: {exc.strerror}")
    print(
        f"wrote {args.out} ({args.format}{'' if args.format == 'mjcf' else ', ' + args.part})",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
