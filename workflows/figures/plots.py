"""The seed paper's figures drawn from sweep results (``loopdem figures DIR [DIR ...]``).

:func:`draw_figures` reads and joins the tables (:mod:`workflows.figures.data`),
fits the collapses (:mod:`workflows.figures.fits`) and draws every figure. Figs. 3,
5, 6, S1, S2a and S5 show the phi family, Figs. 7, 8, S2b and S6 the mu family,
Figs. 9 and S7 every point. Viscosities are the steady ones,
``eta_r = sigma~ / <gd~>_t`` (PHYSICS.md §9), with block standard errors; counts
(edges, loops) are per snapshot, or per particle when the tables mix system sizes.
Fig. 4 needs the per-point ``snapshot.npz`` files (in a sweep folder or store); it
is skipped when they are absent. Fit results and collapse measures go to ``fits.json``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workflows.figures.data import SweepData, close_to, load_results
from workflows.figures.fits import (
    collapse_measures,
    write_fits,
)

__all__ = ["draw_figures"]

#: Colours of loop orders 3..8 in the snapshots (and Fig. S2).
LOOP_COLOURS = {
    3: "#d62728",
    4: "#1f77b4",
    5: "#2ca02c",
    6: "#ff7f0e",
    7: "#9467bd",
    8: "#8c564b",
}
#: The stresses of the seed's Fig. 4 snapshots [sigma0].
SNAPSHOT_STRESSES = (0.1, 1.0, 5.0, 100.0)


def _colours(count: int) -> list[Any]:
    import matplotlib.pyplot as plt

    cmap = plt.get_cmap("viridis")
    return [cmap(0.1 + 0.8 * k / max(count - 1, 1)) for k in range(count)]


def _curves(
    ax: Any,
    data: SweepData,
    kind: str,
    y: np.ndarray,
    err: np.ndarray,
    x: np.ndarray | None = None,
    legend: bool = True,
    mark_jammed: bool = True,
) -> None:
    family = data.family(kind)
    x = data.column("sigma") if x is None else x
    jammed = data.jammed
    marked = False
    for (label, _, rows), colour in zip(family, _colours(len(family)), strict=True):
        flowing = rows[~jammed[rows]]
        ax.errorbar(
            x[flowing],
            y[flowing],
            yerr=err[flowing],
            marker="o",
            ms=3.5,
            lw=1.2,
            capsize=2,
            color=colour,
            label=label,
        )
        stopped = rows[jammed[rows]]
        if stopped.size and mark_jammed:  # no steady state: a mark at the axis top, no value
            from matplotlib.transforms import blended_transform_factory

            top = blended_transform_factory(ax.transData, ax.transAxes)
            ax.plot(
                x[stopped], np.full(stopped.size, 0.96), ls="none", marker="^", ms=6,
                mfc="none", color=colour, transform=top, clip_on=False,
                label=None if marked else "jammed (no steady state; at its stress)",
            )  # fmt: skip
            marked = True
    if legend and family:
        _legend(ax, fontsize=7)


def _legend(ax: Any, fontsize: float) -> None:
    """The axes' legend outside its data: to the right of the axes, top-aligned."""
    ax.legend(
        fontsize=fontsize, frameon=False, loc="upper left", bbox_to_anchor=(1.02, 1.0),
        borderaxespad=0.0,
    )  # fmt: skip


def _log_ticks(ax: Any) -> None:
    """At least two labelled ticks on each log axis of ``ax``, none crowding.

    An axis that holds two powers of ten labels only them; a narrower one also
    labels the ticks at 2 and 5 times a power of ten, or, narrower still, about
    three evenly spaced values (``0.8``, ``1``, ``1.2``).
    """
    from matplotlib.ticker import (
        LogFormatterSciNotation,
        LogLocator,
        MaxNLocator,
        NullFormatter,
        StrMethodFormatter,
    )

    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale != "log":
            continue
        low, high = sorted(axis.get_view_interval())
        if not (0 < low < high < math.inf):
            continue
        powers = math.floor(math.log10(high)) - math.ceil(math.log10(low)) + 1
        if powers >= 2:
            axis.set_minor_formatter(NullFormatter())
            continue
        two_five = LogLocator(subs=(2.0, 5.0))
        ticks = two_five.tick_values(low, high)
        ticks = ticks[(ticks >= low) & (ticks <= high)]
        mantissa = ticks / 10.0 ** np.floor(np.log10(ticks))
        # (LogLocator falls back to linear ticks on a narrow range: count 2 and 5 only)
        at_two_five = np.isclose(mantissa, 2.0) | np.isclose(mantissa, 5.0)
        if powers + np.count_nonzero(at_two_five) >= 2 and at_two_five.all():
            axis.set_minor_locator(two_five)
            axis.set_minor_formatter(
                LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(math.inf, math.inf))
            )
        else:
            axis.set_minor_locator(MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]))
            axis.set_minor_formatter(StrMethodFormatter("{x:.3g}"))


def _fit_number(value: float | None, digits: int = 3) -> str:
    """A fit measure for a title, or "too few points" when the fit could not be made."""
    if value is None or not math.isfinite(value):
        return "too few points"
    return f"{value:.{digits}f}"


def _stress_axis(ax: Any, ylabel: str, log_y: bool = False) -> None:
    ax.set_xscale("log")
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel(r"$\tilde\sigma$")
    ax.set_ylabel(ylabel)


def _title(data: SweepData, kind: str) -> str:
    if kind == "phi":
        return rf"$\mu$ = {data.mu_ref:g}"
    return rf"$\phi$ = {data.phi_ref:g}"


def _sizes(data: SweepData) -> str:
    sizes = sorted({int(v) for v in data.column("n_particles") if np.isfinite(v)})
    return "N = " + ", ".join(str(s) for s in sizes)


def _lay_out(fig: Any) -> None:
    """Log ticks by the final limits (:func:`_log_ticks`), then the tight layout."""
    for ax in fig.axes:
        _log_ticks(ax)
    fig.tight_layout()


def _save(fig: Any, path: Path) -> Path:
    _lay_out(fig)
    fig.savefig(path, dpi=130)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def figure_flow_curves(data: SweepData, kind: str, path: Path) -> Path | None:
    """Figs. 3 and 7: eta_r(sigma~) with the eta_r(gd~) inset, and Z_mu(sigma~)."""
    import matplotlib.pyplot as plt

    if not data.family(kind):
        return None
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    eta, eta_err = data.column("eta_steady_mean"), data.column("eta_steady_err")
    _curves(left, data, kind, eta, eta_err)
    _stress_axis(left, r"$\eta_r = \tilde\sigma / \langle\dot{\tilde\gamma}\rangle$", log_y=True)
    left.set_title(f"(a) {_title(data, kind)}, {_sizes(data)}", fontsize=9)
    inset = left.inset_axes((0.1, 0.58, 0.36, 0.36))  # upper left: low stress, high eta
    rate = data.column("shear_rate_steady")
    _curves(inset, data, kind, eta, eta_err, x=rate, legend=False, mark_jammed=False)
    inset.set_xscale("log")
    inset.set_yscale("log")
    inset.set_xlabel(r"$\dot{\tilde\gamma}$", fontsize=7, labelpad=0)
    inset.set_ylabel(r"$\eta_r$", fontsize=7, labelpad=0)
    inset.tick_params(labelsize=6)
    _curves(right, data, kind, data.column("Z_mu_mean"), data.column("Z_mu_err"))
    _stress_axis(right, r"$Z_\mu$")
    right.set_title(f"(b) {_title(data, kind)}", fontsize=9)
    return _save(fig, path)


def figure_counts(
    data: SweepData, kind: str, names: Sequence[str], labels: Sequence[str], path: Path
) -> Path | None:
    """Counts against sigma~ per curve: Figs. 5, 6, 8, S5, S6."""
    import matplotlib.pyplot as plt

    if not data.family(kind):
        return None
    columns = min(len(names), 2)
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5 * columns, 3.8 * rows), squeeze=False)
    for k, (name, label) in enumerate(zip(names, labels, strict=True)):
        ax = axes.flat[k]
        mean, err, unit = data.count(name)
        _curves(ax, data, kind, mean, err, legend=k == 0)
        _stress_axis(ax, f"{label} ({unit})")
        ax.axvline(1.0, color="grey", ls="--", lw=0.8)
        ax.set_title(f"({chr(97 + k)}) {_title(data, kind)}, {_sizes(data)}", fontsize=9)
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    return _save(fig, path)


def figure_collapse(data: SweepData, measures: dict[str, Any], path: Path) -> Path:
    """Fig. 9: eta_r against Z_mu and against n_3, with the divergence fits."""
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2))
    eta, eta_err = data.column("eta_steady_mean"), data.column("eta_steady_err")
    n3, n3_err, unit = data.count("n_3")
    z_mu, z_err = data.column("Z_mu_mean"), data.column("Z_mu_err")
    inset = right.inset_axes((0.1, 0.6, 0.34, 0.34))
    groups = _all_groups(data)
    jammed = data.jammed
    for (label, group, marker), colour in zip(groups, _colours(len(groups)), strict=True):
        rows = group[~jammed[group]]  # jammed points are not on the curve
        style = {"marker": marker, "ms": 4, "ls": "none", "color": colour, "capsize": 1.5}
        left.errorbar(
            z_mu[rows], eta[rows], xerr=z_err[rows], yerr=eta_err[rows], label=label, **style
        )
        right.errorbar(
            n3[rows], eta[rows], xerr=n3_err[rows], yerr=eta_err[rows], label=label, **style
        )
    drawn = np.where(jammed, np.nan, eta)  # the axis spans the points drawn
    for ax, name, x in ((left, "Z_mu", z_mu), (right, "n_3", n3)):
        _draw_fits(ax, measures.get(name, {}), x, drawn)
    entry = measures.get("n_3", {})
    if "x_j" in entry:
        gap = entry["x_j"] - n3
        for (_, group, marker), colour in zip(groups, _colours(len(groups)), strict=True):
            rows = group[~jammed[group]]
            inset.plot(gap[rows], eta[rows], marker=marker, ms=3, ls="none", color=colour)
        grid = np.geomspace(max(np.nanmin(gap[gap > 0]), 1e-9), np.nanmax(gap), 50)
        inset.plot(grid, 10 ** entry["log10_a"] * grid ** (-entry["alpha"]), "k-", lw=1)
        inset.set_xscale("log")
        inset.set_yscale("log")
        inset.set_xlabel(r"$n_3^J - n_3$", fontsize=7, labelpad=0)
        inset.tick_params(labelsize=6)
    else:
        inset.set_visible(False)
    left.set_xlabel(r"$Z_\mu$")
    right.set_xlabel(f"$n_3$ ({unit})")
    for ax, tag, name in ((left, "a", "Z_mu"), (right, "b", "n_3")):
        ax.set_ylabel(r"$\eta_r$")
        rms = _fit_number(measures.get(name, {}).get("rms_dex"))
        fitted = measures.get("points_fitted", 0)
        rms_text = rms if rms == "too few points" else f"rms {rms} decades"
        ax.set_title(f"({tag}) fit to the {fitted} points with loops: {rms_text}", fontsize=9)
        _legend(ax, fontsize=6)
    return _save(fig, path)


def _draw_fits(ax: Any, entry: dict[str, Any], x: np.ndarray, eta: np.ndarray) -> None:
    """The divergence fit of one collapse variable (and the fixed-exponent one), log eta axis."""
    if "x_j" in entry:
        low, high = entry["x_min"], entry["x_max"]
        end = min(entry["x_j"] - 1e-3 * (high - low), high + 0.15 * (high - low))
        grid = np.linspace(low, end, 200)
        gap = entry["x_j"] - grid
        model = 10 ** entry["log10_a"] * gap ** (-entry["alpha"])
        ax.plot(
            grid,
            model,
            "k-",
            lw=1.2,
            label=rf"fit: $x_J$ = {entry['x_j']:.3g} ± {entry['x_j_err']:.2g}, "
            rf"$\alpha$ = {entry['alpha']:.2g} ± {entry['alpha_err']:.2g}"
            + ("" if entry["converged"] else " (no finite divergence)"),
        )
    seed = entry.get("alpha_fixed")
    if seed is not None:
        low, high = entry.get("x_min", np.nanmin(x)), entry.get("x_max", np.nanmax(x))
        end = min(seed["x_j"] - 1e-3 * (high - low), high + 0.15 * (high - low))
        grid = np.linspace(low, end, 200)
        ax.plot(
            grid,
            10 ** seed["log10_a"] * (seed["x_j"] - grid) ** (-seed["alpha"]),
            "k--",
            lw=1,
            label=rf"$\alpha$ = {seed['alpha']:g} fixed: $x_J$ = {seed['x_j']:.3g} "
            rf"± {seed['x_j_err']:.2g}",
        )
    ax.set_yscale("log")
    finite = eta[np.isfinite(eta) & (eta > 0)]
    if finite.size:
        ax.set_ylim(finite.min() / 1.5, finite.max() * 1.5)


def figure_rigidity_collapse(data: SweepData, measures: dict[str, Any], path: Path) -> Path | None:
    """eta_r against Z_mu, n_3 and the largest rigid cluster's fraction, fits and scatter.

    The seed's comparison of its loop picture with rigidity: the same points, the
    same divergence fit and neighbour scatter for each variable. None when the
    tables have no rigidity columns.
    """
    import matplotlib.pyplot as plt

    if "rigid_largest_fraction" not in measures:
        return None
    eta, eta_err = data.column("eta_steady_mean"), data.column("eta_steady_err")
    n3, n3_err, unit = data.count("n_3")
    panels = [
        ("Z_mu", data.column("Z_mu_mean"), data.column("Z_mu_err"), r"$Z_\mu$"),
        ("n_3", n3, n3_err, f"$n_3$ ({unit})"),
        (
            "rigid_largest_fraction",
            data.column("rigid_largest_fraction_mean"),
            data.column("rigid_largest_fraction_err"),
            "largest rigid cluster / N",
        ),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    groups = _all_groups(data)
    for ax, (name, x, x_err, label), tag in zip(axes, panels, "abc", strict=True):
        for (group, rows, marker), colour in zip(groups, _colours(len(groups)), strict=True):
            ax.errorbar(x[rows], eta[rows], xerr=x_err[rows], yerr=eta_err[rows], marker=marker,
                        ms=4, ls="none", color=colour, capsize=1.5, label=group)  # fmt: skip
        entry = measures.get(name, {})
        _draw_fits(ax, entry, x, eta)
        ax.set_xlabel(label)
        ax.set_ylabel(r"$\eta_r$")
        ax.set_title(
            f"({tag}) rms about the fit: {_fit_number(entry.get('rms_dex'))} dex, "
            f"neighbour scatter {_fit_number(entry.get('neighbour_scatter_fitted_dex'))}",
            fontsize=8,
        )
        _legend(ax, fontsize=6)
    return _save(fig, path)


def _all_groups(data: SweepData) -> list[tuple[str, np.ndarray, str]]:
    """Every (phi, mu, N) curve once, labelled, with a marker per family."""
    phi, mu, n = data.column("phi"), data.column("mu"), data.column("n_particles")
    keys = sorted({(phi[k], mu[k], n[k]) for k in range(len(data))})
    mixed = len({key[2] for key in keys}) > 1
    groups = []
    for p, m, size in keys:
        rows = np.flatnonzero(close_to(phi, p) & close_to(mu, m) & close_to(n, size))
        marker = "o" if close_to(np.array([m]), data.mu_ref)[0] else "s"
        label = f"phi {p:g}, mu {m:g}" + (f", N {size:g}" if mixed else "")
        groups.append((label, rows, marker))
    return groups


def figure_eta_vs_n4(data: SweepData, path: Path) -> Path:
    """Fig. S7: eta_r against n_4, every point."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    eta, eta_err = data.column("eta_steady_mean"), data.column("eta_steady_err")
    n4, n4_err, unit = data.count("n_4")
    groups = _all_groups(data)
    for (label, rows, marker), colour in zip(groups, _colours(len(groups)), strict=True):
        ax.errorbar(
            n4[rows],
            eta[rows],
            xerr=n4_err[rows],
            yerr=eta_err[rows],
            marker=marker,
            ms=4,
            ls="none",
            color=colour,
            capsize=1.5,
            label=label,
        )
    ax.set_yscale("log")
    ax.set_xlabel(f"$n_4$ ({unit})")
    ax.set_ylabel(r"$\eta_r$")
    _legend(ax, fontsize=6)
    return _save(fig, path)


def _top_stress_rows(data: SweepData, kind: str) -> tuple[float, list[tuple[str, int]]]:
    family = data.family(kind)
    sigma = data.column("sigma")
    if not family:
        return float("nan"), []
    top = float(np.nanmax(sigma[np.concatenate([rows for _, _, rows in family])]))
    chosen = []
    for label, _, rows in family:
        at_top = rows[close_to(sigma[rows], top)]
        if at_top.size:
            chosen.append((label, int(at_top[0])))
    return top, chosen


def figure_loops_vs_order(data: SweepData, path: Path) -> Path | None:
    """Fig. S2: n_l against l at the highest stress, per phi and per mu."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    orders = [order for order in range(3, 17) if f"n_{order}_mean" in data.columns]
    drawn = False
    for ax, kind, tag in ((axes[0], "phi", "a"), (axes[1], "mu", "b")):
        top, chosen = _top_stress_rows(data, kind)
        for (label, row), colour in zip(chosen, _colours(len(chosen)), strict=True):
            means = [data.count(f"n_{o}")[0][row] for o in orders]
            errs = [data.count(f"n_{o}")[1][row] for o in orders]
            ax.errorbar(
                orders, means, yerr=errs, marker="o", ms=4, capsize=2, color=colour, label=label
            )
            drawn = True
        if ax.has_data() and any(np.nanmax(line.get_ydata(), initial=0) > 0 for line in ax.lines):
            ax.set_yscale("log")
        ax.set_xlabel("loop order $l$")
        ax.set_ylabel(f"$n_l$ ({data.count('n_3')[2]})")
        ax.set_title(rf"({tag}) $\tilde\sigma$ = {top:g}, {_title(data, kind)}", fontsize=9)
        if chosen:
            _legend(ax, fontsize=7)
    if not drawn:
        import matplotlib.pyplot as plt

        plt.close(fig)
        return None
    return _save(fig, path)


def figure_stress_per_order(data: SweepData, path: Path) -> Path | None:
    """Fig. S1: stress carried per structure at the highest stress, per phi.

    (a) total share of each class (stress_l summed over its loops) [sigma0];
    (b) per structure: stress_l / n_l for loops, per edge for isolated and
    connected edges [sigma0].
    """
    import matplotlib.pyplot as plt

    top, chosen = _top_stress_rows(data, "phi")
    if not chosen:
        return None
    orders = [order for order in range(3, 17) if f"stress_{order}_mean" in data.columns]
    classes = ["I", "C"] + [str(o) for o in orders]  # short: the names crowd a narrow axis
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    positions = np.arange(len(classes))
    for (label, row), colour in zip(chosen, _colours(len(chosen)), strict=True):
        share = [data.column(f"stress_{c}_mean")[row] for c in ("isolated", "connected")]
        share += [data.column(f"stress_{o}_mean")[row] for o in orders]
        number = [data.column(f"{c}_mean")[row] for c in ("isolated", "connected")]
        number += [data.column(f"n_{o}_mean")[row] for o in orders]
        with np.errstate(invalid="ignore", divide="ignore"):
            per = np.where(np.array(number) > 0, np.array(share) / np.array(number), np.nan)
        left.plot(positions, share, marker="o", color=colour, label=label)
        right.plot(positions, per, marker="o", color=colour, label=label)
    for ax, ylabel, tag in (
        (left, r"stress share [$\sigma_0$]", "a"),
        (right, r"stress per structure [$\sigma_0$]", "b"),
    ):
        ax.set_xticks(positions, classes)
        ax.set_xlabel("structure: I isolated, C connected edges, or loop order")
        ax.set_ylabel(ylabel)
        ax.set_title(rf"({tag}) $\tilde\sigma$ = {top:g}, {_title(data, 'phi')}", fontsize=9)
        _legend(ax, fontsize=7)
    return _save(fig, path)


def _snapshot_rows(data: SweepData) -> list[tuple[float, int]]:
    sigma, phi, mu = data.column("sigma"), data.column("phi"), data.column("mu")
    candidates = np.flatnonzero(
        close_to(phi, data.phi_ref)
        & close_to(mu, data.mu_ref)
        & np.array([f is not None for f in data.snapshots], dtype=bool)
    )
    if candidates.size == 0:
        return []
    chosen: list[tuple[float, int]] = []
    for target in SNAPSHOT_STRESSES:
        distance = np.abs(np.log(sigma[candidates] / target))
        row = int(candidates[np.argmin(distance)])
        if all(row != r for _, r in chosen):
            chosen.append((float(sigma[row]), row))
    return chosen


def figure_snapshots(data: SweepData, path: Path) -> Path | None:
    """Fig. 4: frictional network (top) and its loops (bottom) at four stresses."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle, Polygon

    from framework.box import LeesEdwardsBox

    chosen = _snapshot_rows(data)
    if not chosen:
        return None
    fig, axes = plt.subplots(2, len(chosen), figsize=(3.4 * len(chosen), 7), squeeze=False)
    for column, (sigma, row) in enumerate(chosen):
        snapshot = data.snapshots[row]
        assert snapshot is not None
        with np.load(snapshot) as stored:
            snap = {k: stored[k] for k in stored.files}
        lx, ly, offset = (float(v) for v in snap["box"])
        box = LeesEdwardsBox(lx, ly, offset)
        positions, radii = snap["positions"], snap["radii"]
        shifts = [
            np.array([kx * lx + ky * offset, ky * ly]) for ky in (-1, 0, 1) for kx in (-1, 0, 1)
        ]
        discs = []
        for shift in shifts:
            shifted = positions + shift
            visible = (
                (shifted[:, 0] + radii > 0)
                & (shifted[:, 0] - radii < lx)
                & (shifted[:, 1] + radii > 0)
                & (shifted[:, 1] - radii < ly)
            )
            discs += [(shifted[k], radii[k]) for k in np.flatnonzero(visible)]
        for ax in axes[:, column]:
            patches = [Circle((float(c[0]), float(c[1])), float(r)) for c, r in discs]
            ax.add_collection(PatchCollection(patches, facecolor="0.9", edgecolor="0.6", lw=0.3))
            ax.set_xlim(0, lx)
            ax.set_ylim(0, ly)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        start = positions[snap["contact_i"]]
        separation = snap["contact_separation"]
        segments = np.stack([start, start + separation], axis=1)
        images = [segments + shift for shift in shifts]
        axes[0, column].add_collection(
            LineCollection(list(np.concatenate(images)), colors="#d62728", lw=1.0)
        )
        polygons, colours = [], []
        offsets, nodes, order = snap["loop_offsets"], snap["loop_nodes"], snap["loop_order"]
        for q in range(len(order)):
            cycle = nodes[offsets[q] : offsets[q + 1]]
            steps, _ = box.minimal_image(positions[np.roll(cycle, -1)] - positions[cycle])
            vertices = positions[cycle[0]] + np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)[:-1]])
            for shift in shifts:
                shifted = vertices + shift
                low, high = shifted.min(axis=0), shifted.max(axis=0)
                if high[0] < 0 or low[0] > lx or high[1] < 0 or low[1] > ly:
                    continue
                polygons.append(Polygon(shifted, closed=True))
                colours.append(LOOP_COLOURS.get(int(order[q]), "0.3"))
        if polygons:
            axes[1, column].add_collection(
                PatchCollection(polygons, facecolor=colours, edgecolor="k", lw=0.3, alpha=0.8)
            )
        n_frictional = len(snap["contact_i"])
        axes[0, column].set_title(
            rf"$\tilde\sigma$ = {sigma:g}: {n_frictional} frictional contacts", fontsize=9
        )
        axes[1, column].set_title(f"{len(order)} loops (orders 3-8)", fontsize=9)
    handles = [
        plt.Line2D([], [], marker="s", ls="none", color=c, label=f"l = {o}")
        for o, c in LOOP_COLOURS.items()
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.suptitle(
        rf"final snapshots, $\phi$ = {data.phi_ref:g}, $\mu$ = {data.mu_ref:g}, {_sizes(data)}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def draw_figures(
    dirs: Sequence[str | Path] | str | Path,
    out_dir: str | Path | None = None,
    phi_ref: float | None = None,
    mu_ref: float | None = None,
) -> list[Path]:
    """Draw every seed figure the tables allow into ``out_dir``.

    Parameters
    ----------
    dirs : path or sequence of paths
        Sweep output folders (or results tables); several are joined.
    out_dir : str or Path, optional
        Figure folder (default ``<first dir>/figures``).
    phi_ref, mu_ref : float, optional
        Reference values of the families (module docstring).

    Returns
    -------
    list of Path
        The files written: PNG figures and ``fits.json``.
    """
    import matplotlib

    matplotlib.use("Agg")
    if isinstance(dirs, str | Path):
        dirs = [dirs]
    data = load_results(dirs, phi_ref, mu_ref)
    first = Path(dirs[0])
    out = (
        Path(out_dir)
        if out_dir is not None
        else (first if first.is_dir() else first.parent) / "figures"
    )
    out.mkdir(parents=True, exist_ok=True)
    measures = collapse_measures(data)
    written: list[Path | None] = [
        figure_flow_curves(data, "phi", out / "fig3_flow_curves_phi.png"),
        figure_snapshots(data, out / "fig4_snapshots.png"),
        figure_counts(
            data,
            "phi",
            ["isolated", "connected"],
            ["isolated edges", "connected edges"],
            out / "fig5_edges_phi.png",
        ),
        figure_counts(data, "phi", ["n_3", "n_4"], ["$n_3$", "$n_4$"], out / "fig6_n3_n4_phi.png"),
        figure_flow_curves(data, "mu", out / "fig7_flow_curves_mu.png"),
        figure_counts(data, "mu", ["n_3", "n_4"], ["$n_3$", "$n_4$"], out / "fig8_n3_n4_mu.png"),
        figure_collapse(data, measures, out / "fig9_collapse.png"),
        figure_rigidity_collapse(data, measures, out / "fig_rigidity_collapse.png"),
        figure_stress_per_order(data, out / "figS1_stress_per_loop_order.png"),
        figure_loops_vs_order(data, out / "figS2_loops_vs_order.png"),
        figure_counts(
            data,
            "phi",
            ["n_5", "n_6", "n_7", "n_8"],
            ["$n_5$", "$n_6$", "$n_7$", "$n_8$"],
            out / "figS5_n5_n8_phi.png",
        ),
        figure_counts(
            data,
            "mu",
            ["isolated", "connected"],
            ["isolated edges", "connected edges"],
            out / "figS6_edges_mu.png",
        ),
        figure_eta_vs_n4(data, out / "figS7_eta_vs_n4.png"),
    ]
    fits = write_fits(data, measures, out / "fits.json")
    return [p for p in written if p is not None] + [fits]
