"""The 2D letters experiment of the paper (§5.1, §6.1.1, §6.2.1, §6.3), and collecting mouse demonstrations.

``klfd letters --out DIR`` learns every letter (B, D, G, M, O, P) from
trajectory, keyframe and hybrid demonstrations with KLfD, and from
trajectories with GMM+GMR; scores demonstrations and reproductions against
the letter's skeleton; writes DIR/letters.csv, DIR/letters.parquet, the
figures (fig14a.png, fig14b.png, fig03/09/10/11 letter plots) and
DIR/letters.rrd (+ letters.rbl) with every learning stage; and prints the
two tables of Fig. 14 with which of the paper's findings held.

Sources: ``synthetic`` (the simulated mouse teacher, seeded), ``lasa``
(LASA handwriting, scored leave-one-out), or a directory of demonstrations
saved by ``klfd letters collect``.

``klfd letters collect --out DIR`` serves the demonstration page on
127.0.0.1: a click makes a keyframe, a drag a trajectory segment, "Save"
writes the demonstration into DIR.
"""

from __future__ import annotations

HELP = "the 2D letters experiment (and collecting mouse demonstrations)"

EXAMPLES = """examples:
  klfd letters --out runs/letters                        # simulated teacher, 6 letters x TD/KD/HD x 4 demos
  klfd letters --out runs/letters-s3 --seed 3
  klfd letters --out runs/lasa --source lasa             # LASA handwriting, leave-one-out
  klfd letters collect --out runs/my-demos               # then open the printed address
  klfd letters --out runs/mine --source runs/my-demos    # learn from what was collected
  klfd letters --out runs/quick --letters P,O --demos 2 --no-figures
  klfd letters --out runs/split --clustering connected,ordered-split,median-count   \
# paper's clustering and §4.2.1 alternatives
  klfd letters --out runs/paper --learner paper          # the paper's chain as the experiment's KLfD
"""


def configure(parser) -> None:
    from workstation.config_options import add_options, add_overrides
    from workstation.presets import LETTERS, LETTERS_PAPER
    from workstation.stages.letters_stage import LettersConfig

    add_options(parser, LettersConfig)
    add_overrides(parser, type(LETTERS), {"aligned": LETTERS, "paper": LETTERS_PAPER}, skip=("learner", "clustering"))


def run(args) -> int:
    from dataclasses import replace

    from workstation.config_options import apply_overrides, config_from
    from workstation.stages.letters_stage import LettersConfig, check_clusterings, letters_main

    check_clusterings(args.clustering)
    command = config_from(LettersConfig, args)
    learning = apply_overrides(command.preset(), args, skip=("learner", "clustering"))
    if learning != command.preset():
        command = replace(command, learning=learning)
    return letters_main(command)
