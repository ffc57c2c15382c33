"""Shows a krossa run directory in ParaView (paraview.simple): the bodies coloured by a cell
field (fragment_id by default), the walls half transparent and coloured by pressure, at the
last frame.

    pvpython scripts/show_run.py out/box                          # interactive window
    pvpython scripts/show_run.py out/brazilian --color damage --screenshot crack.png
    pvpython scripts/show_run.py out/drum --color velocity --frame 0

A `krossa run` directory has bodies.pvd and one <wall>.pvd per wall; a `krossa brazilian`
directory has frames.pvd (the disc). Colour fields of the bodies: fragment_id, rock_id,
body_id, damage, velocity, angular_velocity.
"""

import argparse
import glob
import os
import sys

from paraview.simple import (
    ColorBy,
    GetActiveViewOrCreate,
    GetAnimationScene,
    GetColorTransferFunction,
    Interact,
    PVDReader,
    Render,
    SaveScreenshot,
    Show,
)

VECTORS = ("velocity", "angular_velocity")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="output directory of krossa run or krossa brazilian")
    parser.add_argument("--color", default="fragment_id", help="cell field of the bodies")
    parser.add_argument("--frame", type=int, default=-1, help="frame index (-1: the last)")
    parser.add_argument("--screenshot", help="write a PNG instead of opening a window")
    args = parser.parse_args(argv)

    bodies_pvd = None
    for name in ("bodies.pvd", "frames.pvd"):
        path = os.path.join(args.run_dir, name)
        if os.path.exists(path):
            bodies_pvd = path
            break
    if bodies_pvd is None:
        sys.exit(f"{args.run_dir}: no bodies.pvd or frames.pvd (is it a krossa run directory?)")
    wall_pvds = sorted(
        p
        for p in glob.glob(os.path.join(args.run_dir, "*.pvd"))
        if os.path.basename(p) not in ("bodies.pvd", "frames.pvd")
    )

    view = GetActiveViewOrCreate("RenderView")
    bodies = PVDReader(registrationName="bodies", FileName=bodies_pvd)
    shown = Show(bodies, view)
    if args.color in VECTORS:
        ColorBy(shown, ("CELLS", args.color, "Magnitude"))
    else:
        ColorBy(shown, ("CELLS", args.color))
    if args.color in ("fragment_id", "rock_id", "body_id"):
        # Neighbouring ids get far-apart colours.
        GetColorTransferFunction(args.color).ApplyPreset("Rainbow Uniform", True)
    shown.SetScalarBarVisibility(view, True)

    for path in wall_pvds:
        name = os.path.splitext(os.path.basename(path))[0]
        wall = PVDReader(registrationName=name, FileName=path)
        wall_shown = Show(wall, view)
        ColorBy(wall_shown, ("CELLS", "pressure"))
        wall_shown.Opacity = 0.3

    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    steps = bodies.TimestepValues  # a single frame gives a number, several a list
    times = list(steps) if isinstance(steps, (list, tuple)) else [steps]
    if times and times[0] is not None:
        scene.AnimationTime = times[args.frame]
    shown.RescaleTransferFunctionToDataRange(False, True)
    view.ResetCamera()
    if args.screenshot:
        SaveScreenshot(args.screenshot, view, ImageResolution=[1280, 800])
    else:
        Render(view)
        Interact(view)


if __name__ == "__main__":
    main(sys.argv[1:])
