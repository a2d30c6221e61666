"""``dualsim-render``: a motion played in PyBullet and in MuJoCo, side by side, as a GIF or
an MP4 (H.264, through the ffmpeg that ``imageio-ffmpeg`` ships).

Each frame shows both engines from the same side camera, with the time and the fitness
so far written on it; after a fall an engine's last frame stays, marked. PyBullet uses
its software renderer; MuJoCo renders offscreen through OSMesa (Debian: libosmesa6).
Without a headless OpenGL, MuJoCo is left out and the render says so.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "osmesa")  # before mujoco is imported: no display here
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import imageio_ffmpeg
import numpy as np
from PIL import Image, ImageDraw

from evolver.gate.tables import stored_motion
from models.errors import InputError
from models.motion import genome
from models.motion.keyframes import Motion
from models.task.scenario import Scenario
from models.vocab import ENGINES
from runtime.cli import fail, renamed, run_command
from sims.task.evaluator import make_engine
from sims.task.kick import run_episode

PROG = "dualsim-render"


def frames_of(
    engine_name: str, motion: Motion, fps: int, size: tuple[int, int]
) -> tuple[list[np.ndarray], list[str], str]:
    """Frames and captions of one episode at ``fps``, and how it ended."""
    engine = make_engine(engine_name)
    frames: list[np.ndarray] = []
    captions: list[str] = []
    every = max(1, round(1 / (fps * engine.settings.control_dt)))
    ticks = [0]

    def snap(t: float, fitness: float) -> None:
        ticks[0] += 1
        if ticks[0] % every == 0:
            frames.append(engine.render(*size))
            captions.append(f"{engine_name}  t = {t:4.1f} s  fitness {fitness:6.0f}")

    try:
        episode = run_episode(engine, motion, Scenario(), on_tick=snap)
        if episode.fell:
            frames.append(engine.render(*size))
            captions.append(
                f"{engine_name}  fell at {episode.upright_time:.2f} s  "
                f"fitness {episode.fitness:.0f}"
            )
    finally:
        engine.close()
    end = f"fell at {episode.upright_time:.2f} s" if episode.fell else "stood"
    return frames, captions, f"{engine_name}: {end}, fitness {episode.fitness:.0f}"


def compose(columns: list[tuple[list[np.ndarray], list[str]]], n: int) -> list[Image.Image]:
    out = []
    for i in range(n):
        tiles = []
        for frames, captions in columns:
            k = min(i, len(frames) - 1)  # after a fall, the last frame stays
            tile = Image.fromarray(frames[k])
            draw = ImageDraw.Draw(tile)
            draw.rectangle((0, 0, tile.width, 14), fill=(0, 0, 0))
            draw.text((4, 2), captions[min(i, len(captions) - 1)], fill=(255, 255, 255))
            tiles.append(tile)
        frame = Image.new("RGB", (sum(t.width for t in tiles), tiles[0].height))
        x = 0
        for t in tiles:
            frame.paste(t, (x, 0))
            x += t.width
        out.append(frame)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--candidate", metavar="ID", help="a candidate, by its id (with --db)")
    src.add_argument("--motion", type=Path, help="motion file")
    src.add_argument("--genome", help="genome as 104 hex digits")
    parser.add_argument("--db", type=Path, help="run store holding --candidate")
    parser.add_argument(
        "--out", type=Path, required=True, help="the animation: .gif, or .mp4 (H.264)"
    )
    parser.add_argument("--fps", type=int, default=10, help="frames per second (default 10)")
    parser.add_argument(
        "--size",
        type=int,
        nargs=2,
        default=(320, 240),
        metavar=("W", "H"),
        help="each engine's picture, pixels (default 320 240)",
    )
    parser.add_argument(
        "--engine",
        action="append",
        choices=ENGINES,
        help="an engine to draw (repeatable; default both, side by side)",
    )
    renamed(parser, "--engines", "--engine, repeated (--engine bullet --engine mujoco)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_command(PROG, lambda: render(args))


def render(args: argparse.Namespace) -> int:
    if args.out.suffix.lower() not in WRITERS:
        raise InputError(f"{args.out}: write {' or '.join(WRITERS)}")
    if not 1 <= args.fps <= 50:
        raise InputError(f"--fps must be 1..50, got {args.fps}")
    if args.candidate:
        if args.db is None:
            raise InputError("--candidate needs --db")
        motion = stored_motion(args.db, args.candidate)
    elif args.motion:
        motion = Motion.load(args.motion)
    else:
        motion = genome.decode(genome.from_hex(args.genome))
    columns, endings = [], []
    for name in dict.fromkeys(args.engine or ENGINES):
        try:
            frames, captions, ending = frames_of(name, motion, args.fps, tuple(args.size))
        except Exception as exc:  # a missing headless OpenGL shows up only when rendering
            print(
                f"{PROG}: {name} cannot render here ({type(exc).__name__}: {exc}); left out",
                file=sys.stderr,
            )
            continue
        columns.append((frames, captions))
        endings.append(ending)
    if not columns:
        return fail(PROG, "no engine could render")
    n = max(len(f) for f, _ in columns)
    WRITERS[args.out.suffix.lower()](compose(columns, n), args.out, args.fps)
    print(f"wrote {args.out}: {n} frames at {args.fps} fps; " + "; ".join(endings), file=sys.stderr)
    return 0


def write_gif(images: list[Image.Image], out: Path, fps: int) -> None:
    images[0].save(out, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0)


def write_mp4(images: list[Image.Image], out: Path, fps: int) -> None:
    """H.264 in yuv420p, which every player takes (it needs even sizes: odd ones are padded)."""
    width, height = images[0].size
    even = (width + width % 2, height + height % 2)
    writer = imageio_ffmpeg.write_frames(
        str(out), even, fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=1
    )
    writer.send(None)
    try:
        for image in images:
            frame = Image.new("RGB", even)
            frame.paste(image, (0, 0))
            writer.send(np.asarray(frame, dtype=np.uint8).tobytes())
    finally:
        writer.close()


WRITERS = {".gif": write_gif, ".mp4": write_mp4}


if __name__ == "__main__":
    sys.exit(main())
