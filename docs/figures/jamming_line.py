"""The tables and figures of docs/reproduction.md, "The jamming line at N = 1000 and 2000".

Run from the repository root (after or during the sweeps; cells still running are
listed as pending)::

    python docs/figures/jamming_line.py

It reads the jamming-line store (``docs/sweeps/jamming-line/``: N = 500 with three
seeds, 1000 with two, 2000 with one), the N = 500 store (``docs/sweeps/seed-n500/``,
seed 1, 20 strain units, the viscosity threshold it ran with), the N = 200 store
(``docs/sweeps/seed-small-implicit/``, implicit springs, the viscosity threshold 1e7
by the same test as N = 500 then) and the convergence
study (``docs/sweeps/jam-convergence/``), prints per state and N the runs' outcome
("k of M jammed", the jam strains, eta_r and n_3 of the runs that flowed), n_3 / N at
each jam against the N = 500 range under both readings of the seed's n3J = 150, and
the CPU time of each part, and writes ``docs/figures/jamming-line/cells.csv``,
``flow_curves.png`` (eta_r against sigma~, every N) and ``jam_strain.png`` (the jam
strain against N). With ``--update-report`` it writes its tables into the report
between their markers (``<!-- jamming-line:cells -->`` ...).
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from workflows.figures.jamming_line import (  # noqa: E402
    N3_PER_PARTICLE_N500,
    Cell,
    Outcome,
    apply_rejudged,
    cells,
    n3j_sizes,
    store_outcomes,
)

ROOT = Path(__file__).resolve().parents[2]
SWEEPS = ROOT / "docs" / "sweeps"
OUT = ROOT / "docs" / "figures" / "jamming-line"
#: the nine states of the jamming-line sweep: (phi, mu, sigma~)
STATES = [
    (0.78, 10.0, 30.0), (0.79, 1.0, 30.0), (0.78, 1.0, 100.0), (0.79, 1.0, 100.0),
    (0.78, 10.0, 100.0), (0.78, 1.0, 30.0), (0.79, 1.0, 10.0), (0.78, 10.0, 10.0),
    (0.78, 0.1, 100.0),
]  # fmt: skip
JAM_STATES = STATES[:5]
RATE_CONTROL = ROOT / "docs" / "figures" / "jam_rate_control.csv"
#: undecided points re-judged from their last checkpoint (benchmarks/jam_flicker.py --record)
REJUDGED = OUT / "rejudged.csv"
REPORT = ROOT / "docs" / "reproduction.md"
#: the markdown tables of this run, by the name of their marker in the report
TABLES: dict[str, list[str]] = {}


def _update_report() -> None:
    """Write each table between its markers ``<!-- jamming-line:NAME -->`` in the report."""
    text = REPORT.read_text()
    for name, lines in TABLES.items():
        begin, end = f"<!-- jamming-line:{name} -->", f"<!-- /jamming-line:{name} -->"
        if begin not in text or end not in text:
            raise SystemExit(f"{REPORT}: no markers {begin} ... {end} for the {name} table")
        head, rest = text.split(begin, 1)
        text = head + begin + "\n" + "\n".join(lines) + "\n" + end + rest.split(end, 1)[1]
    REPORT.write_text(text)


def _gather() -> dict[str, list[Outcome]]:
    parts: dict[str, list[Outcome]] = {}
    for name in ("jamming-line", "seed-n500", "seed-small-implicit", "jam-convergence"):
        if (SWEEPS / name / "points").is_dir():
            parts[name] = apply_rejudged(store_outcomes(SWEEPS / name), REJUDGED)
    return parts


def _by_state(outcomes: list[Outcome]) -> dict[tuple[float, float, float, int], Cell]:
    wanted = set(STATES)
    return {k: c for k, c in cells(outcomes).items() if k[:3] in wanted}


def _planned() -> dict[tuple[float, float, float, int], list[str]]:
    """The point ids of every cell of the jamming-line sweep file."""
    planned: dict[tuple[float, float, float, int], list[str]] = {}
    for point_id, scene in _scenes(ROOT / "configs" / "sweeps" / "jamming-line.yaml").items():
        key = (scene.particles.area_fraction, scene.models[2].friction.mu,
               scene.control.stress, scene.particles.n)  # fmt: skip
        planned.setdefault(key, []).append(point_id)
    return planned


def _unfinished(ids: list[str], done: set[str]) -> str:
    """``k running (at strains ...), m not started`` for the ids not yet in the store."""
    from framework.checkpoint import read_checkpoint

    running, waiting = [], 0
    for point_id in ids:
        if point_id in done:
            continue
        path = SWEEPS / "jamming-line" / "in-progress" / f"{point_id}.checkpoint.npz"
        if path.is_file():
            running.append(read_checkpoint(path).strain)
        else:
            waiting += 1
    parts = []
    if running:
        reached = ", ".join(f"{s:.3g}" for s in sorted(running))
        parts.append(f"{len(running)} unfinished (checkpoint in the store at strain {reached})")
    if waiting:
        parts.append(f"{waiting} not started")
    return "; ".join(parts)


def _csv_cpu_hours(path: Path) -> tuple[float, int]:
    """CPU hours in the ``cpu_s`` column of a results CSV and its rows (0, 0 if absent)."""
    if not path.is_file():
        return 0.0, 0
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return sum(float(r["cpu_s"]) for r in rows) / 3600.0, len(rows)


def _cost(parts: dict[str, list[Outcome]]) -> None:
    """The CPU hours each part of this study took, measured (the ``cost`` table)."""
    from framework.checkpoint import read_checkpoint

    lines = ["| part | CPU hours | of |", "|---|---|---|"]
    for name in ("jamming-line", "jam-convergence"):
        runs = parts.get(name, [])
        spent = [r.cpu_minutes for r in runs if math.isfinite(r.cpu_minutes)]
        running = sorted((SWEEPS / name / "in-progress").glob("*.checkpoint.npz"))
        held = [float(read_checkpoint(path).header.get("cpu_seconds", 0.0)) for path in running]
        lines.append(
            f"| sweep store {name} | {sum(spent) / 60 + sum(held) / 3600:.2f} | "
            f"{len(spent)} finished runs, {len(held)} unfinished, counted to the last checkpoint |"
        )
    for label, path in (("rate control", RATE_CONTROL), ("re-judging", REJUDGED)):
        hours, rows = _csv_cpu_hours(path)
        lines.append(f"| {label} | {hours:.2f} | {rows} runs |")
    TABLES["cost"] = lines


def _print_cells(grouped: dict[tuple[float, float, float, int], Cell]) -> list[dict]:
    planned = _planned()
    for key in planned:
        grouped.setdefault(key, Cell(*key))
    grouped = dict(sorted(grouped.items()))
    rows = []
    lines = ["| phi | mu | sigma~ | N | runs | outcome | eta_r (flowing) | n_3 / N (flowing) |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for (phi, mu, sigma, n), cell in grouped.items():
        eta, eta_err = cell.flowing_mean("eta_r")
        n3, n3_err = cell.flowing_mean("n_3")
        sources = sorted({r.source for r in cell.runs})
        outcome = cell.verdict if cell.runs else ""
        rest = _unfinished(planned.get((phi, mu, sigma, n), []), {r.point_id for r in cell.runs})
        outcome = "; ".join(p for p in (outcome, rest) if p)
        row = {
            "phi": phi, "mu": mu, "sigma": sigma, "n": n, "runs": len(cell.runs),
            "outcome": outcome, "eta_r": eta, "eta_r_err": eta_err,
            "n_3_per_particle": n3 / n, "n_3_per_particle_err": n3_err / n,
            "n_3_at_jam_per_particle": ";".join(f"{v:.4f}" for v in cell.n3_at_jam_per_particle()),
            "sources": ";".join(sources),
        }  # fmt: skip
        rows.append(row)
        flowing = f"{eta:.4g} ± {eta_err:.2g}" if math.isfinite(eta) else ""
        per = f"{n3 / n:.4f} ± {n3_err / n:.4f}" if math.isfinite(n3) else ""
        lines.append(f"| {phi:g} | {mu:g} | {sigma:g} | {n} | {len(cell.runs)} | {outcome} "
                     f"| {flowing} | {per} |")  # fmt: skip
    TABLES["cells"] = lines
    return rows


def _flow_curves(parts: dict[str, list[Outcome]]) -> None:
    everything = [o for runs in parts.values() for o in runs if o.source != "jam-convergence"]
    grouped = cells(everything)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    colours = {200: "#9e9e9e", 500: "#1f77b4", 1000: "#ff7f0e", 2000: "#d62728"}
    for ax, (phi, mu) in zip(axes, [(0.78, 1.0), (0.79, 1.0), (0.78, 10.0)], strict=True):
        for n, colour in colours.items():
            keys = sorted(k for k in grouped if k[:2] == (phi, mu) and k[3] == n)
            xs, ys, errs, stopped = [], [], [], []
            for key in keys:
                eta, err = grouped[key].flowing_mean("eta_r")
                if math.isfinite(eta):
                    xs.append(key[2]), ys.append(eta), errs.append(err)
                if any(r.status != "completed" for r in grouped[key].runs):
                    stopped.append(key[2])
            if xs:
                ax.errorbar(xs, ys, yerr=errs, color=colour, marker="o")
            if stopped:
                ax.scatter(stopped, [3e5] * len(stopped), color=colour, marker="^", s=40)
        ax.set(xscale="log", yscale="log", xlabel="sigma~", title=f"phi {phi:g}, mu {mu:g}")
    for n, colour in colours.items():  # every N in the legend, on the first panel
        axes[0].errorbar([], [], color=colour, marker="o", label=f"N = {n}")
    axes[0].set_ylabel("steady eta_r of the runs that flowed")
    axes[0].scatter([], [], color="k", marker="^", label="a run jammed or undecided")
    axes[0].legend(loc="center left", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "flow_curves.png", dpi=120)
    plt.close(fig)


def _jam_strains(grouped: dict[tuple[float, float, float, int], Cell]) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = {"jammed": "o", "completed": "^", "undecided (creeping)": "s", "truncated": "D"}
    rejudged = "v"  # a jam found from the last checkpoint: its strain is an upper bound
    for k, state in enumerate(JAM_STATES):
        colour = f"C{k}"
        for key, cell in grouped.items():
            if key[:3] != state:
                continue
            for run in cell.runs:
                filled = colour if run.status == "jammed" else "none"
                marker = rejudged if run.rejudged else markers[run.status]
                ax.scatter(run.n * (1 + 0.03 * (k - 2)), run.strain, marker=marker,
                           edgecolors=colour, facecolors=filled, s=45)  # fmt: skip
        ax.plot(
            [], [], color=colour, label=f"phi {state[0]:g}, mu {state[1]:g}, sigma~ {state[2]:g}"
        )
    for status, marker in markers.items():
        ax.scatter([], [], marker=marker, edgecolors="k", facecolors="none", label=status)
    ax.scatter([], [], marker=rejudged, edgecolors="k", facecolors="k",
               label="jammed by (re-judged from the last checkpoint)")  # fmt: skip
    ax.set(xscale="log", yscale="log", xlabel="N", ylabel="strain: at the jam (filled), reached")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(OUT / "jam_strain.png", dpi=120)
    plt.close(fig)


def _setting(run: Outcome, scene: dict) -> str:
    """The one setting a convergence run changed, in words (and the reversal bound, if on)."""
    integrator, contact = scene["integrator"], scene["models"][2]
    if integrator.get("springs") == "explicit":
        words = f"explicit, dt <= tau ({integrator['dt_max']:.3g})"
    elif integrator.get("disp_max", 1e-3) < 1e-3:
        words = f"implicit, disp_max {integrator['disp_max']:.3g}"
    else:
        words = f"implicit, kn x {contact['kn'] / max(1e3, 100 * run.sigma):g}"
    return words + _bound(scene)


def _bound(scene: dict) -> str:
    """The suffix ``, reversal bound`` when the scene runs under the slip-reversal bound."""
    return ", reversal bound" if scene["integrator"].get("reversal_floor") else ""


def _print_convergence(runs: list[Outcome], line: list[Outcome]) -> None:
    scenes = _scenes(ROOT / "configs" / "studies" / "jam_convergence.yaml")
    line_scenes = _scenes(ROOT / "configs" / "sweeps" / "jamming-line.yaml")
    lines = [
        "| state (N = 500, seed 1) | setting | outcome | strain | CPU min |",
        "|---|---|---|---|---|",
    ]
    baseline = {(r.phi, r.mu, r.sigma): r for r in line if r.n == 500 and r.seed == 1}
    for run in sorted(runs, key=lambda r: JAM_STATES.index((r.phi, r.mu, r.sigma))):
        scene = scenes[run.point_id].model_dump()
        state = f"phi {run.phi:g}, mu {run.mu:g}, sigma~ {run.sigma:g}"
        base = baseline.pop((run.phi, run.mu, run.sigma), None)  # once per state
        if base is not None:
            numbers = f"{base.status} | {base.strain:.4g} | {base.cpu_minutes:.1f}"
            setting = "implicit, disp_max 1e-3, kn x 1" + _bound(
                line_scenes[base.point_id].model_dump()
            )
            lines.append(f"| {state} | {setting} (jamming-line) | {numbers} |")
        lines.append(f"| {state} | {_setting(run, scene)} | {run.status} | {run.strain:.4g} | "
                     f"{run.cpu_minutes:.1f} |")  # fmt: skip
    TABLES["convergence"] = lines


def _scenes(sweep_file: Path) -> dict:
    """The resolved scene of every point of a sweep file, by point id."""
    from workflows.sweep.points import expand
    from workflows.sweep.spec import load_sweep

    return {point.id: point.scene for point in expand(load_sweep(sweep_file))}


def _print_rate_control() -> None:
    lines = [
        "| point | before | kn x | sigma_xy at 0, 0.1, 0.25, 0.5, 1 of the strain | "
        "ratio to kn x 1 | share of the imposed stress held |",
        "|---|---|---|---|---|---|",
    ]
    with open(RATE_CONTROL) as handle:
        for row in csv.DictReader(handle):
            stresses = ", ".join(f"{float(row[f'sigma_xy_at_{f}']):.3g}"
                                 for f in ("0", "0.1", "0.25", "0.5", "1"))  # fmt: skip
            before = f"{row['status_before']} at {float(row['from_strain']):.3g}"
            ratios = f"{float(row['ratio_to_first']):.2f} | {float(row['held']):.3g}"
            lines.append(
                f"| {row['point']} | {before} | {float(row['factor']):g} | {stresses} | {ratios} |"
            )
    TABLES["rate"] = lines


def main() -> None:
    """Print the tables and write cells.csv and the two figures."""
    OUT.mkdir(parents=True, exist_ok=True)
    parts = _gather()
    line = parts.get("jamming-line", []) + parts["seed-small-implicit"]
    grouped = _by_state(line)
    rows = _print_cells(grouped)
    with open(OUT / "cells.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    print("\nclaim 10: n_3 / N at each jam, against", N3_PER_PARTICLE_N500, "at N = 500")
    for key, cell in grouped.items():
        for value in cell.n3_at_jam_per_particle():
            sizes = n3j_sizes(value)
            print(f"  {key}: {value:.4f} (n3J = 150 at N = {sizes['loops']:.0f} as loops, "
                  f"{sizes['edges']:.0f} as edges)")  # fmt: skip
    _cost(parts)
    if "jam-convergence" in parts:
        _print_convergence(parts["jam-convergence"], parts.get("jamming-line", []))
    if RATE_CONTROL.is_file():
        _print_rate_control()
    for name, lines in TABLES.items():
        print(f"\n{name}:\n" + "\n".join(lines))
    _flow_curves(parts)
    _jam_strains(grouped)
    if "--update-report" in sys.argv[1:]:
        _update_report()


if __name__ == "__main__":
    main()
