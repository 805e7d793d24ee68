"""Command line: ``sklearn-mocap demo`` (also ``python -m sklearn_mocap demo``).

The demo is the README's main job: it needs no file of the user's. It fits a
partial solver ensemble on synthetic walking people, labels people it never
saw with simulated occlusions and ghosts, and prints the paper's per-marker
table (false assignments, false occlusions) with the recall of present markers.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _demo(args) -> int:
    from .datasets import make_synthetic_gait
    from .ensemble import GreedyBottomUp, PartialSolverEnsembleSearch
    from .metrics import false_assignment_rate, false_occlusion_rate, labeling_report, present_recall
    from .simulation import simulate_frames

    people = make_synthetic_gait(n_people=args.people, n_frames_per_person=args.frames, random_state=args.seed)
    groups = np.asarray(people.groups)
    held_out = np.isin(groups, people.subjects[-args.held_out :])
    print(
        f"Synthetic gait: {args.people} people, {len(groups)} frames; fitting on "
        f"{args.people - args.held_out} people, labeling {args.held_out} others."
    )
    search = PartialSolverEnsembleSearch(
        strategy=GreedyBottomUp(max_candidates=args.max_candidates),
        target_hit_rate=args.target_hit_rate,
        n_occlusions=args.occlusions,
        max_solver_size=args.max_solver_size,
        random_state=args.seed,
        verbose=1,
    )
    tic = time.perf_counter()
    search.fit(people.marker_arrays[~held_out], groups=groups[~held_out])
    fit_seconds = time.perf_counter() - tic
    sizes = sorted(len(s.subset_) for s in search.solvers_)
    print(f"Fitted {len(search.solvers_)} partial solvers (sizes {sizes}) in {fit_seconds:.0f} s.")

    frames, truth = simulate_frames(
        people.marker_arrays[held_out], n_occlusions=args.occlusions, n_ghosts=args.ghosts,
        ghost_mode="volume", rigid_motion=True, random_state=args.seed,
    )
    search.predict(frames[:10])  # compile before timing
    tic = time.perf_counter()
    labels = search.predict(frames)
    seconds = time.perf_counter() - tic
    report = labeling_report(truth, labels, people.marker_names)
    with np.printoptions(precision=2):
        print(report[["FA #", "FA %", "FO #", "FO %", "recall %"]].round(2).to_string())
    print(
        f"\n{len(frames)} held-out frames, {args.occlusions} occlusions and {args.ghosts} ghosts each: "
        f"FA {false_assignment_rate(truth, labels):.2%}, "
        f"FO {false_occlusion_rate(truth, labels, len(people.marker_names)):.2%}, "
        f"recall {present_recall(truth, labels):.2%}; {len(frames) / seconds:,.0f} frames/s."
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sklearn-mocap",
        description="Label optical motion-capture point clouds from geometry alone.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="fit on synthetic people, label held-out ones, print the table")
    demo.add_argument("--people", type=int, default=8, help="synthetic people (default 8)")
    demo.add_argument("--held-out", type=int, default=2, help="people never seen in fitting (default 2)")
    demo.add_argument("--frames", type=int, default=250, help="frames per person (default 250)")
    demo.add_argument("--occlusions", type=int, default=2, help="markers removed per frame (default 2)")
    demo.add_argument("--ghosts", type=int, default=1, help="ghost points added per frame (default 1)")
    demo.add_argument("--target-hit-rate", type=float, default=0.99, help="solver target hit rate (default 0.99)")
    demo.add_argument("--max-solver-size", type=int, default=6, help="largest partial solver (default 6)")
    demo.add_argument("--max-candidates", type=int, default=40, help="search frontier per level (default 40)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    demo.set_defaults(run=_demo)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``sklearn-mocap`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "held_out", 1) >= getattr(args, "people", 2):
        parser.error("--held-out must be smaller than --people")
    try:
        return args.run(args)
    except (ValueError, OSError) as exc:
        print(f"sklearn-mocap: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
