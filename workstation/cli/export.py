"""Export a recorded session's usable demonstrations as a LeRobot dataset
v3.0 directory or a robomimic HDF5 file, for the policy-learning tools.

One episode (demo) per usable demonstration, one frame per recorded physics
step (240 fps for the sessions' 1/240 s step; ``--fps`` a divisor of it keeps
every k-th step); observation.state = the 7
joint positions and the tool pose in the object frame, action = the next
frame's state (``recorder.datasets``, the feature table in ``docs/datasets.md``).
``--video`` renders camera images of every frame with pybullet's CPU
renderer and encodes them to MP4 (AV1). OUT must not exist (an empty
directory is accepted); the export is written under a temporary name and
renamed when complete.
"""

from __future__ import annotations

HELP = "export a session as a LeRobot v3 dataset or a robomimic HDF5 file"

EXAMPLES = """examples:
  klfd export runs/scoop --format lerobot --out runs/scoop-lerobot
  klfd export runs/scoop --format lerobot --out runs/scoop-video --video --camera front --camera side
  klfd export runs/scoop --format lerobot --out runs/scoop-30fps --fps 30 --video   # every 8th step
  klfd export runs/scoop --format robomimic --out runs/scoop.hdf5
  lerobot-doctor check runs/scoop-lerobot --fail-on fail     # check the dataset
  klfd learn runs/scoop-lerobot --out runs/scoop-from-dataset # learn from it again
"""

FORMATS = ("lerobot", "robomimic")


def configure(parser) -> None:
    parser.add_argument("directory", metavar="DIR", help="session directory (with demos/ and manifest.json)")
    parser.add_argument("--format", required=True, choices=FORMATS, help="lerobot (a directory) or robomimic (a file)")
    parser.add_argument("--out", required=True, help="the new dataset directory (lerobot) or .hdf5 file (robomimic)")
    parser.add_argument("--fps", type=int, default=None,
                        help="frames per second: a divisor of the recording's rate (default: the rate, 240, every "
                             "recorded step; a lower rate keeps every k-th step "
                             "and is not what klfd learn learns from)")
    parser.add_argument("--video", action="store_true", help="lerobot: render camera videos of every frame")
    parser.add_argument("--camera", action="append", default=None, choices=("front", "side"),
                        help="lerobot --video: camera to render, repeatable (default front)")
    parser.add_argument("--video-size", default="128x96", help="lerobot --video: WIDTHxHEIGHT pixels (default 128x96)")


def _video(args):
    from klfd.errors import UserError
    from recorder.datasets.camera_frames import CameraVideos

    if not args.video:
        if args.camera or args.video_size != "128x96":
            raise UserError("--camera, --video-size: only with --video")
        return None
    if args.format != "lerobot":
        raise UserError("--video: only for --format lerobot")
    try:
        width, height = (int(v) for v in args.video_size.lower().split("x"))
    except ValueError:
        raise UserError(f"--video-size {args.video_size!r}: expected WIDTHxHEIGHT, e.g. 128x96") from None
    try:
        return CameraVideos(cameras=tuple(dict.fromkeys(args.camera or ["front"])), width=width, height=height)
    except ValueError as error:
        raise UserError(str(error)) from None


def run(args) -> int:
    import sys
    import time
    from pathlib import Path

    from klfd.errors import UserError
    from recorder.datasets.episode_frames import at_rate, episode_frames
    from recorder.datasets.output_paths import new_directory, new_file, refuse_existing
    from workstation.learn_session import read_usable

    video = _video(args)
    out = Path(args.out)
    refuse_existing(out, "dataset" if args.format == "lerobot" else "file")
    if args.format == "robomimic" and out.suffix.lower() not in (".hdf5", ".h5"):
        raise UserError(f"--out {out}: expected a .hdf5 file name for --format robomimic")
    clock = time.perf_counter()
    recorded, skipped = read_usable(Path(args.directory), minimum=1)
    for line in skipped:
        print(f"klfd export: warning: {line}", file=sys.stderr)
    episodes = []
    for r in recorded:
        try:
            episodes.append(episode_frames(r))
        except ValueError as error:  # a channel missing from one file: the others are still exported
            print(f"klfd export: warning: {error}; skipped", file=sys.stderr)
    if not episodes:
        raise UserError(f"{args.directory}: no demonstration could be exported (see the warnings above)")
    try:
        episodes = at_rate(episodes, args.fps)
    except ValueError as error:
        raise UserError(str(error)) from None
    if args.format == "lerobot":
        from recorder.datasets.lerobot_writer import write_lerobot

        with new_directory(out) as root:
            result = write_lerobot(episodes, root, video)
        print(f"{out}: LeRobot dataset v3.0, {result.episodes} episodes, {result.frames} frames at {result.fps} fps, "
              f"task {result.task!r}" + (f", videos {', '.join(result.cameras)}" if result.cameras else ""))
        if video is not None:
            print(f"video: {video.frames_rendered} images rendered at {video.milliseconds_per_frame:.1f} ms each "
                  f"({video.width}x{video.height}, TinyRenderer), encoding {video.seconds_encoding:.1f} s")
    else:
        from recorder.datasets.robomimic_writer import write_robomimic

        with new_file(out) as temporary:
            result = write_robomimic(episodes, temporary)
        print(f"{out}: robomimic HDF5, {result.demos} demos, {result.samples} samples, "
              f"train {len(result.train)} / valid {len(result.valid)}")
    print(f"time: {time.perf_counter() - clock:.2f} s")
    return 0
