"""Offscreen render of the robot on the field, and a close-up of it in front of the ball.

    MUJOCO_GL=egl python experiments/render_scene.py                      # -> outputs/scene.png
    MUJOCO_GL=egl python experiments/render_scene.py --out docs/scene.png # refresh the README's picture

By default the picture goes to ``outputs/scene.png`` under the current directory (where ``pgrc``
writes its runs too), so running the script never changes a tracked file; ``--out`` names any path.

Left: the whole field from behind the robot's start (opponent goal, yellow, to its left); right:
a close-up of the robot standing in front of the ball at the start of ``attack_left``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from pgrc_plugins.soccer.world import SoccerWorld  # noqa: E402

from pgrc.commands.bench import Study  # noqa: E402

STUDY = Study(
    doc="Offscreen render of the robot on the field, and a close-up of it in front of the ball",
    smoke=[], expect="wrote outputs/scene.png", out="--out", out_file="scene.png",
)

WIDTH, HEIGHT = 960, 720


def camera(lookat, distance: float, azimuth: float, elevation: float) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    return cam


def render(world: SoccerWorld, cam: mujoco.MjvCamera) -> np.ndarray:
    with mujoco.Renderer(world.model, HEIGHT, WIDTH) as renderer:
        renderer.update_scene(world.data, cam)
        return renderer.render()


def save_png(image: np.ndarray, path: Path) -> None:
    """Write an RGB uint8 image as PNG (matplotlib's writer: no extra dependency)."""
    import matplotlib.image

    path.parent.mkdir(parents=True, exist_ok=True)
    matplotlib.image.imsave(path, image)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path("outputs") / "scene.png"),
                    help="PNG to write (default: outputs/scene.png; docs/scene.png is the README's picture)")
    args = ap.parse_args()
    world = SoccerWorld()
    world.reset()
    world.walk(1.0, 0.0, 0.0)
    for _ in range(40):  # mid-stride, 0.32 s into the walk
        world.tick()
    field = render(world, camera((0.45, 0.45, 0.0), 3.3, 90.0, -32.0))
    close = render(world, camera((0.25, 0.0, 0.07), 0.8, -120.0, -16.0))
    save_png(np.concatenate([field, close], axis=1), Path(args.out))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
