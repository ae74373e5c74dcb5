"""Learn the KLfD skill (SPD) and the GMM+GMR baseline from a recorded
session, and write every learning stage to DIR/learn.rrd.

Two KLfD learners: the robot preset's ``aligned`` (joint keyframes after a
dense alignment) into DIR/model/klfd.spd.json, and the paper's chain
(§4.1-§4.3) into DIR/model/klfd_paper.spd.json (evaluated as ``klfd_paper``).

Reads DIR/demos/*.mcap (skipping unreadable files with a warning naming
them), filters at 2 Hz in the object frame, and writes DIR/model/klfd.spd.json,
DIR/model/gmm_gmr.json (trajectory sessions), DIR/learn.rrd with its
blueprints (learn.rbl and one learn.<view>.rbl per view). Prints the
demonstrations used, keyframes per demonstration, clusters and time taken.

DIR may also be a LeRobot v3 dataset (``klfd export``'s, or one recorded
elsewhere): its episodes become the demonstrations (``--pose-column``,
``--pose-start``, ``--object-column``) and the results go to ``--out``.
"""

from __future__ import annotations

HELP = "learn SPD and GMM+GMR skills from a recorded session"

EXAMPLES = """examples:
  klfd learn runs/scoop
  klfd learn runs/place --threshold 0.01            # coarser keyframes (weighted metres)
  klfd learn runs/pour --no-recording               # models only
  klfd view runs/scoop/learn.rrd --web              # then look at every stage
  klfd learn runs/scoop-lerobot --out runs/from-dataset   # DIR a LeRobot v3 dataset (klfd export)

parameters (robot states [px py pz qx qy qz qw] in the object frame): the
robot preset of workstation/presets.py; --threshold 0.005 weighted units is
5 mm of position, or about 5.7 degrees of tool orientation with
--quaternion-weight 0.1 (|dq| ~ angle/2).
"""


def early_start(argv: list[str]):
    """Start the learning recording's process now, before this command's
    imports (``workstation.learning_recording``, ``docs/cold-start.md``);
    None for help or ``--no-recording``. ``run`` gets it as ``args.early_start``."""
    if any(arg in ("-h", "--help", "--no-recording") for arg in argv):
        return None
    from workstation.learning_recording import RecordingProcess

    return RecordingProcess()


def configure(parser) -> None:
    from klfd.learning import LEARNERS
    from workstation.learn_session import LearnSettings
    from workstation.presets import ROBOT, ROBOT_PAPER, ROBOT_QUATERNION_WEIGHT

    parser.add_argument("directory", metavar="DIR", help="session directory (with demos/ and manifest.json)")
    parser.add_argument("--learner", default=None, choices=LEARNERS,
                        help="learner of model/klfd.spd.json: aligned (the preset's) or paper; the paper's is always "
                             "written to model/klfd_paper.spd.json")
    parser.add_argument("--threshold", type=float, default=None,
                        help=f"threshold of that learner, weighted units (default {ROBOT.threshold:g} for aligned, "
                             f"{ROBOT_PAPER.threshold:g} for paper)")
    parser.add_argument("--quaternion-weight", type=float, default=None,
                        help=f"weight of each quaternion component against metres (default {ROBOT_QUATERNION_WEIGHT:g})")
    parser.add_argument("--cutoff-hz", type=float, default=None,
                        help=f"Gaussian filter cut-off in Hz (default {ROBOT.cutoff_hz:g})")
    parser.add_argument("--keyframe-speed", type=float, default=None,
                        help=f"weighted units per second between untimed keyframes (default {ROBOT.keyframe_speed:g})")
    parser.add_argument("--gmm-components", type=int, default=LearnSettings.gmm_components,
                        help=f"GMM components (default {LearnSettings.gmm_components})")
    parser.add_argument("--seed", type=int, default=LearnSettings.gmm_seed,
                        help=f"seed of the GMM initialisation (default {LearnSettings.gmm_seed})")
    parser.add_argument("--no-recording", action="store_true", help="do not write learn.rrd")
    _configure_dataset_input(parser)


# --- a LeRobot v3 dataset as input (recorder.datasets.lerobot_reader) -------------------------------

def _configure_dataset_input(parser) -> None:
    from recorder.datasets.lerobot_reader import DEFAULT_POSE_COLUMN

    group = parser.add_argument_group("when DIR is a LeRobot v3 dataset (it has meta/info.json)")
    group.add_argument("--out", default=None, help="directory for the models and learn.rrd (required for a dataset)")
    group.add_argument("--pose-column", default=DEFAULT_POSE_COLUMN,
                       help=f"frame column holding the tool pose [px py pz qx qy qz qw] (default {DEFAULT_POSE_COLUMN})")
    group.add_argument("--pose-start", type=int, default=0,
                       help="index of px within that column (default 0; e.g. 7 for klfd's observation.state)")
    group.add_argument("--object-column", default=None,
                       help="frame column with the object's pose in the same frame; the poses are then expressed in "
                            "the object's pose at each episode's first frame (default: poses already in the object frame)")


def _dataset_demonstrations(args):
    """(directory for the results, a function reading the dataset's
    demonstrations) or (args.directory, None) for a recorded session."""
    from pathlib import Path

    from klfd.errors import UserError
    from recorder.datasets.lerobot_reader import is_lerobot_dataset
    from workstation.learn_session import read_dataset_usable

    dataset = Path(args.directory)
    if not is_lerobot_dataset(dataset):
        if args.out is not None:
            raise UserError(f"--out: only for a LeRobot dataset; {dataset} has no meta/info.json "
                            "(a session's results go into the session)")
        return args.directory, None
    if args.out is None:
        raise UserError(f"{dataset}: a LeRobot dataset; give --out DIR for the models and learn.rrd")
    out = Path(args.out)
    if out.resolve() == dataset.resolve():
        raise UserError(f"--out {out}: the dataset itself; give another directory")

    def read():
        demonstrations = read_dataset_usable(dataset, args.pose_column, args.pose_start, args.object_column)
        out.mkdir(parents=True, exist_ok=True)  # once the dataset has been read: a bad one leaves no --out
        return demonstrations

    return out, read

# -----------------------------------------------------------------------------------------------------


def run(args) -> int:
    import sys

    from klfd.errors import UserError
    from workstation.cli.learning_options import with_options
    from workstation.learn_session import LearnSettings, learn_session
    from workstation.presets import ROBOT, ROBOT_PAPER, robot_weights

    weights = None if args.quaternion_weight is None else robot_weights(args.quaternion_weight)
    learning = with_options(ROBOT_PAPER if args.learner == "paper" else ROBOT, {
        "--threshold": ("threshold", args.threshold),
        "--quaternion-weight": ("weights", weights),
        "--cutoff-hz": ("cutoff_hz", args.cutoff_hz),
        "--keyframe-speed": ("keyframe_speed", args.keyframe_speed),
    })
    try:
        settings = LearnSettings(learning=learning, gmm_components=args.gmm_components, gmm_seed=args.seed,
                                 write_recording=not args.no_recording)
    except ValueError as error:  # the only field LearnSettings itself checks
        raise UserError(f"--gmm-components: {error}") from None
    directory, read = _dataset_demonstrations(args)
    result = learn_session(directory, settings, recording=getattr(args, "early_start", None), read=read)
    for line in result.skipped:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.notes:
        print(f"klfd learn: warning: {line}", file=sys.stderr)
    for line in result.summary_lines():
        print(line)
    return 0
