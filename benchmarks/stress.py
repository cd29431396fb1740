"""Stress suite: both solvers far from the nominal crawler, one parameter at a time.

For every case (EA~, EI~, α~, ε_v, κ1, Q~, dt, N over the ranges of issue 6)
the nominal scene runs ``--periods`` periods with that one value changed, and
the table gives: whether it completed, Newton iterations per step, rejected
(halved) steps, the energy-balance residual (Kirchhoff moment balance, so the
balance is exact up to the scheme), and the stride against a refined reference
of the same case (2N nodes, dt/2). A case that fails says why.

    python benchmarks/stress.py [--solvers box,fem] [--periods 5] [--set dim=3] [--markdown docs/stress.md]

``--set`` applies further overrides to every case (``--set dim=3`` runs the suite on the
3D solvers). ``--markdown FILE`` writes the table into the section "The table" of FILE
(or "The table, <overrides>" with ``--set``), replacing that section only.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from fem_rod.observables import energy_budget, measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"
CASES = [
    ("EA", [["EA=100"], ["EA=1e4"], ["EA=1e6"], ["EA=1e9"], ["body.inextensible=true"]]),
    ("EI", [["EI=0.1"], ["EI=1"], ["EI=100"], ["EI=1e3"], ["EI=1e4"]]),
    ("alpha", [["alpha=0"], ["alpha=0.01"], ["alpha=1"], ["alpha=10"], ["alpha=100"], ["alpha=1000"]]),
    ("eps_v", [["eps_v=0.1"], ["eps_v=1e-2"], ["eps_v=1e-4"], ["eps_v=1e-5"], ["eps_v=1e-6"]]),
    ("kappa1", [["kappa1=0.5"], ["kappa1=1"], ["kappa1=2"], ["kappa1=5"]]),
    ("Q", [["Q=6.6"], ["Q=198"], ["Q=660"]]),
    ("dt", [["dt=0.05"], ["dt=0.005"], ["dt=0.0005"]]),
    ("N", [["N=10"], ["N=100"], ["N=200"], ["N=400"]]),
]
BASE = ['body.moment_balance="kirchhoff"']


def refined(overrides: list[str], scene) -> list[str]:
    """The case with twice the resolution of its own scene (the case's N or dt replaced, not given twice)."""
    kept = [o for o in overrides if o.split("=")[0] not in ("N", "dt", "numerics.N", "numerics.dt")]
    return kept + [f"N={2 * scene.numerics.N - 1}", f"dt={scene.numerics.dt / 2}"]


def run_case(solver: str, overrides: list[str], periods: float, reference: bool, common: list[str]) -> dict:
    scene = load_scene(NOMINAL, BASE + common + overrides + [f"periods={periods}", "run.measure_periods=1"])
    started = time.perf_counter()
    result = simulate(scene, solver)
    row = {"solver": solver, "case": " ".join(o.split("=")[0].split(".")[-1] + "=" + o.split("=")[1]
                                              for o in overrides),
           "completed": result.completed, "message": result.message, "wall_s": time.perf_counter() - started,
           "steps": result.stats.n_steps, "rejected": result.stats.rejected_steps,
           "iterations_per_step": result.stats.newton_iterations / max(result.stats.substeps, 1)}
    if not result.completed:
        return row
    row["energy_residual"] = energy_budget(result.trajectory, scene).relative_residual()
    row["stride"] = measure_gait(result.trajectory, scene.period, 1).stride
    if reference:
        fine_scene = load_scene(NOMINAL, BASE + common + refined(overrides, scene) + [
            f"periods={periods}", "run.measure_periods=1"])
        fine = simulate(fine_scene, solver)
        if fine.completed:
            row["reference"] = measure_gait(fine.trajectory, fine_scene.period, 1).stride
            row["stride_error"] = abs(row["stride"] - row["reference"]) / max(abs(row["reference"]), 1e-3)
        else:
            row["reference_failed"] = fine.message
    return row


def format_rows(rows: list[dict], markdown: bool) -> str:
    header = ["solver", "case", "ok", "it/step", "rejected", "energy res.", "stride", "vs refined", "wall s"]
    lines = []
    if markdown:
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    else:
        lines.append(" ".join(f"{h:>12s}" for h in header))
    for row in rows:
        fmt = lambda key, spec: (format(row[key], spec) if key in row and row[key] is not None  # noqa: E731
                                 and not (isinstance(row[key], float) and math.isnan(row[key])) else "—")
        cells = [row["solver"], row["case"], "yes" if row["completed"] else "NO", fmt("iterations_per_step", ".2f"),
                 str(row["rejected"]), fmt("energy_residual", ".1e"), fmt("stride", "+.5f"),
                 fmt("stride_error", ".1e"), fmt("wall_s", ".1f")]
        lines.append("| " + " | ".join(cells) + " |" if markdown else " ".join(f"{c:>12s}" for c in cells))
        if not row["completed"]:
            lines.append(("| | | failed: " + row["message"] + " | | | | | | |") if markdown
                         else f"{'':>12s} failed: {row['message']}")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--solvers", default="box,fem")
    parser.add_argument("--periods", type=float, default=5.0)
    parser.add_argument("--no-reference", action="store_true", help="skip the refined reference runs")
    parser.add_argument("--only", help="comma-separated case groups (EA, EI, alpha, eps_v, kappa1, Q, dt, N)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="an override for every case, e.g. dim=3")
    parser.add_argument("--markdown", type=Path, help="also write the table into this Markdown file's section")
    args = parser.parse_args()
    groups = [g for g, _ in CASES] if args.only is None else args.only.split(",")
    rows = []
    for solver in args.solvers.split(","):
        for group, variants in CASES:
            if group not in groups:
                continue
            for overrides in variants:
                row = run_case(solver, overrides, args.periods, not args.no_reference, args.set)
                rows.append(row)
                print(format_rows([row], markdown=False).split("\n", 1)[1], flush=True)
    if args.markdown is not None:
        title = "The table" + (", " + " ".join(args.set) if args.set else "")
        command = " ".join(["python benchmarks/stress.py", f"--periods {args.periods:g}",
                            *(f"--set {o}" for o in args.set)])
        write_section(args.markdown, title, f"<!-- {command} -->\n\n" + format_rows(rows, markdown=True) + "\n")


def write_section(path: Path, title: str, body: str) -> None:
    """Replace (or append) the section ``## title`` of a Markdown file, up to the next ``## ``."""
    text = path.read_text() if path.exists() else ""
    heading = f"## {title}\n"
    start = text.find(heading)
    if start < 0:
        text = text.rstrip("\n") + ("\n\n" if text else "") + heading + "\n" + body
    else:
        end = text.find("\n## ", start + len(heading))
        rest = "" if end < 0 else text[end:]
        text = text[:start] + heading + "\n" + body + rest
    path.write_text(text)


if __name__ == "__main__":
    main()
