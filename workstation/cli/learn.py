"""Learn the KLfD skill (SPD) and the GMM+GMR baseline from a recorded
session, and write every learning stage to DIR/learn.rrd.

Reads DIR/demos/*.mcap (skipping unreadable files with a warning naming
them), filters at 2 Hz in the object frame, and writes DIR/model/klfd.spd.json,
DIR/model/gmm_gmr.json (trajectory sessions), DIR/learn.rrd with its
blueprints (learn.rbl and one learn.<view>.rbl per view). Prints the
demonstrations used, keyframes per demonstration, clusters and time taken.
"""

from __future__ import annotations

HELP = "learn SPD and GMM+GMR skills from a recorded session"

EXAMPLES = """examples:
  klfd learn runs/scoop
  klfd learn runs/place --threshold 0.01            # coarser keyframes (weighted metres)
  klfd learn runs/pour --no-recording               # models only
  klfd view runs/scoop/learn.rrd --web              # then look at every stage

parameters (robot states [px py pz qx qy qz qw] in the object frame):
  --threshold 0.005 weighted units: 5 mm of position, or about 5.7 degrees of
  tool orientation with --quaternion-weight 0.1 (|dq| ~ angle/2).
"""


def configure(parser) -> None:
    parser.add_argument("directory", metavar="DIR", help="session directory (with demos/ and manifest.json)")
    parser.add_argument("--threshold", type=float, default=0.005,
                        help="conversion error threshold, weighted units (default 0.005)")
    parser.add_argument("--quaternion-weight", type=float, default=0.1,
                        help="weight of each quaternion component against metres (default 0.1)")
    parser.add_argument("--cutoff-hz", type=float, default=2.0, help="Gaussian filter cut-off in Hz (default 2)")
    parser.add_argument("--keyframe-speed", type=float, default=0.1,
                        help="weighted units per second between untimed keyframes (default 0.1)")
    parser.add_argument("--gmm-components", type=int, default=10, help="GMM components (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the GMM initialisation (default 0)")
    parser.add_argument("--no-recording", action="store_true", help="do not write learn.rrd")


def run(args) -> int:
    import sys

    from klfd.errors import UserError
    from workstation.learn_session import LearnSettings, learn_session

    import math

    if args.gmm_components < 1:
        raise UserError(f"--gmm-components: expected a positive integer, got {args.gmm_components}")
    if not (math.isfinite(args.quaternion_weight) and args.quaternion_weight >= 0):
        raise UserError(f"--quaternion-weight: expected a non-negative number, got {args.quaternion_weight}")
    for option in ("threshold", "cutoff_hz", "keyframe_speed"):
        value = getattr(args, option)
        if not (math.isfinite(value) and value > 0):
            raise UserError(f"--{option.replace('_', '-')}: expected a positive number, got {value}")
    settings = LearnSettings(threshold=args.threshold, quaternion_weight=args.quaternion_weight,
                             cutoff_hz=args.cutoff_hz, keyframe_speed=args.keyframe_speed,
                             gmm_components=args.gmm_components, gmm_seed=args.seed,
                             write_recording=not args.no_recording)
    result = learn_session(args.directory, settings)
    for line in result.skipped:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.notes:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.summary_lines():
        print(line)
    return 0
