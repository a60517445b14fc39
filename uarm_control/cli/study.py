"""``study``: seed 000's whole comparative study in one command — design, run, record, score.

1. design the robust controllers (or reuse ``--design-file``) → ``OUT/design.json``;
2. for each law (ct, h2, hinf, h2hinf, mu) and disturbance (none, td1, td2) run the APA
   experiment in lockstep with the real nodes in this process (``--realtime``: separate
   processes in realtime mode) and record a rosbag2 bag → ``OUT/bags/<law>_<disturbance>``;
3. score every bag offline (E_τ, L2, eq. 28) and print Table 5 (γ's) and Tables 6–8 with the
   seed's values beside ours; write ``OUT/results.json``, ``OUT/report.md`` and the figures
   ``OUT/figures/*.png`` (per controller like Figs. 4–7, per run, and a comparison chart).

``--seed 001``: seed 001's four Chen–Lee–Feng designs, Johansson's reference and the law on the
UArm II in configuration AAA, through the nodes in lockstep → ``OUT/design.json``,
``OUT/bags/<case>``, ``OUT/results.json`` (one record per run), ``OUT/figures`` (Figs. 2–9).

``--seed 004``: seed 004's LMI controllers K (with the robust-stability constraint) and K̂
(without) of problems (14) and (22) with their SSV analysis (δ complex and real), and each on the
nonlinear joint under Fig. 7(a)'s disturbance ((14)'s through the nodes in lockstep, (22)'s
ROS-free) → ``OUT/design.json``, ``OUT/design_22.json``, ``OUT/bags/<method>``, ``OUT/results.json``
(γ, RS / NP / RP peaks, one record per run), ``OUT/figures`` (Figs. 3–7); ``--design-file`` reuses a
``design --seed 004`` file.

Parameters of the nodes come from the shipped ``config/*.yaml`` (``--config DIR`` for others).
"""
from __future__ import annotations

import argparse
import functools
import os
import sys
from pathlib import Path

import numpy as np

from ..contract import APA_LAWS, SEED000, SEED000_DISTURBANCE_PROFILES, SEED001, SEED004
from ..errors import UarmError
from ..harness.config import rig_plant_parameters
from ..harness.seed001 import run_seed001
from ..harness.seed004 import run_seed004
from ..harness.study import MARKER, StudyOptions, prepare_output, run_study
from .common import add_jobs_argument, add_list_argument, add_rig_argument, command

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="study", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n".join(__doc__.split("\n")[2:]))
    p.add_argument("--seed", default=SEED000, choices=(SEED000, SEED001, SEED004),
                   help="000: the comparative study (default); 001: the Chen-Lee-Feng cases; "
                        "004: the LMI controllers of the flexible joint")
    p.add_argument("--output", default="results", help="output folder (default: results)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing output folder even if it is not a previous study's")
    p.add_argument("--design-file", help="reuse this design file instead of running the synthesis")
    add_list_argument(p, "--laws", APA_LAWS, allowed=APA_LAWS)
    add_list_argument(p, "--disturbances", SEED000_DISTURBANCE_PROFILES, allowed=SEED000_DISTURBANCE_PROFILES)
    p.add_argument("--storage", default="sqlite3", choices=("sqlite3", "mcap"))
    p.add_argument("--realtime", action="store_true",
                   help="separate processes in realtime mode instead of lockstep in this process")
    p.add_argument("--config", type=Path, help="folder with plant.yaml, controller.yaml, disturbance.yaml")
    add_rig_argument(p, "seed 000's plant")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_jobs_argument(p, "lockstep runs at a time, each in its own process and ROS domain, at most one per run "
                         "(results do not depend on it; realtime: always 1)")
    return p


class Progress:
    """A one-line progress bar on stderr (one line per run when stderr is not a terminal)."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        self.total, self.done, self.enabled = total, 0, enabled
        self.tty = sys.stderr.isatty()
        self.label = ""

    def update(self, label: str, fraction: float) -> None:
        self.label = label
        if not (self.enabled and self.tty):
            return
        share = (self.done + min(1.0, fraction)) / self.total
        filled = int(30 * share)
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} {label:<24s}")
        sys.stderr.flush()

    def finish_one(self, message: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        if self.tty:
            sys.stderr.write("\r" + " " * 70 + "\r")
        sys.stderr.write(f"[{self.done}/{self.total}] {message}\n")
        sys.stderr.flush()


@command
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    jobs = 1 if args.realtime else (args.jobs or min(len(args.laws) * len(args.disturbances), os.cpu_count() or 1))
    options = StudyOptions(output=Path(args.output), overwrite=args.overwrite, design_file=args.design_file,
                           laws=tuple(args.laws), disturbances=tuple(args.disturbances), storage=args.storage,
                           realtime=args.realtime, config=args.config, figures=not args.no_figures, jobs=jobs,
                           rig=args.rig,
                           command="study " + " ".join(argv if argv is not None else sys.argv[1:]))
    try:
        rig_plant_parameters(args.rig, args.config)  # a bad --rig fails before anything is written
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(f"study: {error}") from None
    try:
        out = prepare_output(options.output, options.overwrite)
    except OSError as error:  # FileExistsError included: a foreign folder
        raise SystemExit(f"study: {error}") from None
    if args.seed == SEED001:
        return _seed001(args, out, jobs)
    if args.seed == SEED004:
        return _seed004(args, out, jobs)
    progress = Progress(len(options.laws) * len(options.disturbances), enabled=not args.no_progress)

    def done(record: dict) -> None:
        label = record["law"] + "/" + record["disturbance"]
        if not record["complete"]:  # at once, in one line
            progress.finish_one(f"{label:<12s} DID NOT COMPLETE: {record['fault_reason'] or 'cut short'}")
            return
        progress.finish_one(f"{label:<12s} plant time {record['plant_time_s']:.3f} s in "
                            f"{record['wall_time_s']:.1f} s wall")

    try:
        result = run_study(options, lambda message: print(message, flush=True),
                           on_progress=progress.update, on_done=done)
    except (FileNotFoundError, ValueError) as error:
        raise SystemExit(f"study: {error}") from None
    print()
    print(result.table5_text)
    print()
    print(result.tables_text)
    print(result.setpoints_text)
    print()
    print(result.summary)
    print(f"wrote {out / MARKER}, {out / 'report.md'}, {len(result.runs)} bags in {out / 'bags'}"
          + (f", {len(result.figures)} figures in {out / 'figures'}" if result.figures else ""))
    if result.incomplete:
        names = ", ".join(f"{r['law']}/{r['disturbance']}" for r in result.incomplete)
        print(f"study: {len(result.incomplete)} of {len(result.runs)} runs did not complete ({names}); "
              f"their records say complete: false", file=sys.stderr)
        return 1
    return 0


def _run_seed(run, args: argparse.Namespace, out: Path, jobs: int) -> dict:
    """Seed 001's or 004's study (``run``: ``run_seed001`` / ``run_seed004``), its log printed."""
    results = run(out, jobs=min(jobs, os.cpu_count() or 1), config=args.config,
                  figures=not args.no_figures, log=lambda message: print(message, flush=True))
    print()
    return results


def _wrote(out: Path, results: dict) -> None:
    print(f"wrote {out / MARKER}, {out / 'design.json'}, {len(results['runs'])} bags in {out / 'bags'}"
          + (f", {len(results['figures'])} figures in {out / 'figures'}" if results["figures"] else "")
          + f" in {results['study']['wall_time_s']:.1f} s")


def _seed001(args: argparse.Namespace, out: Path, jobs: int) -> int:
    results = _run_seed(run_seed001, args, out, jobs)
    print("| case | model | gamma | R | rms error 0–10 s (rad) | rms error 5–10 s (rad) | max error (rad) |"
          " peak torque (N·m) | E_tau (N·m·s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results["runs"]:
        steady = "–" if r["rms_error_steady_rad"] is None else f"{r['rms_error_steady_rad']:.4f}"
        gamma = "∞" if r["gamma"] is None else f"{r['gamma']:.3g}"
        R = np.asarray(r["R"])
        weight = f"{R[0, 0]:g} I" if np.array_equal(R, R[0, 0] * np.eye(len(R))) else "(ω_z M_0(0))⁻¹"
        print(f"| {r['case']} | {r['model']} | {gamma} | {weight} | {r['rms_error_rad']:.4f} | {steady} | "
              f"{r['max_abs_error_rad']:.3f} | {r['peak_torque']:.1f} | {r['E_tau']:.1f} |")
    _wrote(out, results)
    return 0


def _ssv_cell(ssv: dict, key: str) -> str:
    return f"{ssv[key]['peak']:.3f}"


def _seed004(args: argparse.Namespace, out: Path, jobs: int) -> int:
    try:
        results = _run_seed(functools.partial(run_seed004, design_file=args.design_file), args, out, jobs)
    except UarmError as error:
        raise SystemExit(f"study: error: {type(error).__name__}: {error}") from None
    design = results["design"]
    rows = [("(14)", m, d) for m, d in design["methods"].items()]
    rows += [("(22)", a["method"], a["design"]) for a in design["problem_22"] if a["solved"]]
    print("| problem | controller | order (full / exported) | gamma (full / exported) | ||W_P S|| | mu_RS complex "
          "(full / exported) | mu_RS real (full / exported) | mu_NP | mu_RP complex / real | 1/K(1) (rad per N·m) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for problem, method, d in rows:
        s, x = d["ssv"], d["exported"]["ssv"]
        print(f"| {problem} | {method} | {d['order']} / {d['exported']['order']} | {d['gamma']:.4f} / "
              f"{d['exported']['gamma']:.4f} | {d['channels']['W_P S']:.4f} | {s['rs_peak']:.3f} / {x['rs_peak']:.3f} "
              f"| {s['rs_real_peak']:.3f} / {x['rs_real_peak']:.3f} | {_ssv_cell(s, 'NP')} | {_ssv_cell(s, 'RP')} / "
              f"{_ssv_cell(s, 'RP_real')} | {d['stationary_q_m_per_N_m']:.4f} |")
    for attempt in design["problem_22"]:
        if not attempt["solved"]:
            print(f"| (22) | {attempt['method']} | not solved: {attempt['error']} |")
    print()
    runs = [("(14)", r) for r in results["runs"]]
    runs += [("(22)", a["run"]) for a in design["problem_22"] if a.get("run")]
    print("| problem | controller | max abs q_a (rad) | peak u (N·m) | beyond Psi before / after 25 s "
          "| mean q_m 45–50 s (rad) |")
    print("|---|---|---|---|---|---|")
    for problem, r in runs:
        print(f"| {problem} | {r['method']} | {r['max_abs_arm_rad']:.3f} | {r['peak_torque']:.2f} | "
              f"{100 * r['high_stiffness_share_before']:.1f} % / {100 * r['high_stiffness_share_after']:.1f} % | "
              f"{r['mean_motor_rad']:.4f} |")
    _wrote(out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
