"""dualsim-render: a real animation from both engines, offscreen."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from models.motion.keyframes import sample_kick

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent


def osmesa() -> bool:
    out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, check=False).stdout
    return "libOSMesa" in out


@pytest.mark.slow
def test_render_writes_a_non_blank_animation_of_the_right_length(tmp_path):
    motion = tmp_path / "kick.json"
    sample_kick().save(motion)
    out = tmp_path / "kick.gif"
    proc = subprocess.run(
        [
            str(BIN / "dualsim-render"),
            "--motion",
            str(motion),
            "--out",
            str(out),
            "--fps",
            "4",
            "--size",
            "160",
            "120",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    engines = 2 if osmesa() else 1
    if engines == 1:
        assert "mujoco cannot render here" in proc.stderr
    gif = Image.open(out)
    assert gif.n_frames == 20  # 5 s at 4 frames per second: the sample kick stands throughout
    assert gif.size == (160 * engines, 120)
    frames = []
    for i in (0, 10, 19):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB"), dtype=float))
    for f in frames:
        for k in range(engines):
            tile = f[14:, k * 160 : (k + 1) * 160]  # below the caption bar
            assert tile.std() > 10  # a robot on a floor, not a blank image
    assert np.abs(frames[0] - frames[1]).mean() > 1  # the robot moved between frames


def test_render_writes_an_mp4_every_player_takes(tmp_path):
    motion = tmp_path / "kick.json"
    sample_kick().save(motion)
    out = tmp_path / "kick.mp4"
    proc = subprocess.run(
        [
            *(str(BIN / "dualsim-render"), "--motion", str(motion), "--out", str(out)),
            *("--fps", "4", "--size", "161", "121", "--engine", "bullet"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["codec"] == "h264" and meta["fps"] == 4.0
    assert tuple(meta["size"]) == (162, 122)  # odd sizes padded: yuv420p needs even ones
    frames = [np.frombuffer(f, np.uint8).reshape(122, 162, 3) for f in reader]
    assert len(frames) == 20  # 5 s at 4 frames per second
    assert frames[0][14:].std() > 10  # a robot on a floor, not a blank image
    assert np.abs(frames[0].astype(float) - frames[10]).mean() > 1  # and it moved


def test_render_refuses_what_it_cannot_write(tmp_path):
    proc = subprocess.run(
        [str(BIN / "dualsim-render"), "--genome", "7" * 104, "--out", str(tmp_path / "kick.avi")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "write .gif or .mp4" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "kick.avi").exists()
