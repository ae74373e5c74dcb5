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
"""

from __future__ import annotations

HELP = "learn SPD and GMM+GMR skills from a recorded session"

EXAMPLES = """examples:
  klfd learn runs/scoop
  klfd learn runs/place --threshold 0.01            # coarser keyframes (weighted metres)
  klfd learn runs/pour --no-recording               # models only
  klfd view runs/scoop/learn.rrd --web              # then look at every stage

parameters (robot states [px py pz qx qy qz qw] in the object frame): the
robot preset of workstation/presets.py; --threshold 0.005 weighted units is
5 mm of position, or about 5.7 degrees of tool orientation with
--quaternion-weight 0.1 (|dq| ~ angle/2).
"""


def early_start(argv: list[str]):
    """Start the learning recording's process now, before this command's
    imports (``workstation.learning_recording_process``, ``docs/cold-start.md``);
    None for help or ``--no-recording``. ``run`` gets it as ``args.early_start``."""
    if any(arg in ("-h", "--help", "--no-recording") for arg in argv):
        return None
    from workstation.learning_recording_process import RecordingProcess

    return RecordingProcess()


def configure(parser) -> None:
    from workstation.config_options import add_options, add_overrides
    from workstation.presets import ROBOT, ROBOT_PAPER, ROBOT_QUATERNION_WEIGHT
    from workstation.stages.learn_stage import LearnConfig

    add_options(parser, LearnConfig)
    add_overrides(parser, type(ROBOT), {"aligned": ROBOT, "paper": ROBOT_PAPER}, skip=("learner",))
    parser.add_argument("--quaternion-weight", type=float, default=None,
                        help=f"weight of each quaternion component against metres: --weights 1,1,1,W,W,W,W "
                             f"(default {ROBOT_QUATERNION_WEIGHT:g})")


def run(args) -> int:
    import math
    from dataclasses import replace

    from klfd.errors import UserError
    from workstation.config_options import apply_overrides, config_from
    from workstation.presets import robot_weights
    from workstation.stages.learn_stage import LearnConfig, learn_main

    command = config_from(LearnConfig, args)
    if args.quaternion_weight is not None:
        if hasattr(args, "weights"):
            raise UserError("--quaternion-weight and --weights: give one of them")
        if not (math.isfinite(args.quaternion_weight) and args.quaternion_weight >= 0):
            raise UserError(f"--quaternion-weight: expected a non-negative finite number, got {args.quaternion_weight}")
        args.weights = robot_weights(args.quaternion_weight)
    learning = apply_overrides(command.preset(), args, skip=("learner",))
    if learning != command.preset():
        command = replace(command, learning=learning)
    return learn_main(command, recording=getattr(args, "early_start", None))
