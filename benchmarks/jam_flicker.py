"""What keeps a still-looking state from passing the standstill test? Count the restarts.

A point that ends ``undecided (creeping)`` with its strain frozen has had every
standstill window restarted (PHYSICS.md §8.8) by the strain, a non-affine
displacement or a contact made or broken. This script continues the point's last
checkpoint with the same scene (no observers), runs the standstill detector of the
scene over ``--steps`` steps and prints the strain and time advanced, the restarts by
cause, and for the steps where contacts were made or broken their number and the
reduced gaps [a_bar] of the pairs that changed. The same pairs at the same gaps
changing on a fixed cycle is a limit cycle of the step at contacts that carry almost
no force, not a rearrangement (docs/reproduction.md, "The jamming line at N = 1000
and 2000"). With ``--frictional`` a second detector sees only the frictional contacts
(those above the critical load, the network the loops are read from) and the script
says at which step, if any, that detector passes: the state is then jammed in every
respect but the flicker of contacts that carry less than the critical load.

With ``--record CSV`` the verdict of the scene's standstill test over the
continuation (with its cycle windows, ``run.jam_still_cycle``) goes to one row per
point of CSV (replacing the point's earlier row): how an ``undecided`` point is
re-judged from its last checkpoint when the test changed after it ran
(:func:`workflows.figures.jamming_line.apply_rejudged` reads the rows). With
``--reversal-floor A`` the continuation runs under the slip-reversal bound
(``integrator.reversal_floor``, PHYSICS.md §8.9), and the row says so: how a point
left undecided by the period-2 swing of a sliding contact is judged without it.

Run::

    python -m benchmarks.jam_flicker runs/jamming-line/points/POINT --steps 3000
    python -m benchmarks.jam_flicker runs/jamming-line/points/POINT --steps 400 \
        --record docs/figures/jamming-line/rejudged.csv
    python -m benchmarks.jam_flicker runs/jamming-line/points/POINT --steps 3000 \
        --reversal-floor 1e-4 --record docs/figures/jamming-line/rejudged.csv
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from benchmarks.common import POINT_HELP, checkpointed_point
from framework.jamming import StandstillDetector
from framework.state import NOT_FRICTIONAL, State
from workflows.build import build_simulation, jam_criterion
from workflows.figures.jamming_line import record_verdict

#: how many steps with contact changes are printed
SHOWN = 9


def frictional_view(state: State) -> SimpleNamespace:
    """The state as the standstill detector reads it, with only its frictional contacts."""
    frictional = state.contacts.friction_state != NOT_FRICTIONAL
    contacts = SimpleNamespace(keys=state.contacts.keys[frictional])
    return SimpleNamespace(
        time=state.time, strain=state.strain, positions=state.positions, box=state.box,
        contacts=contacts,
    )  # fmt: skip


def main() -> None:
    """Continue the checkpoint and print what restarted the standstill windows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("point", help=POINT_HELP)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--frictional", action="store_true",
                        help="also judge with the frictional contacts only")  # fmt: skip
    parser.add_argument("--record", type=Path, help="CSV to write the verdict to")
    parser.add_argument(
        "--reversal-floor", type=float, help="continue under the slip-reversal bound, floor [a]"
    )
    args = parser.parse_args()
    overrides = {"observers": [], "run.checkpoints": False}
    if args.reversal_floor is not None:
        overrides["integrator.reversal_floor"] = args.reversal_floor
    point_id, scene, checkpoint = checkpointed_point(args.point, overrides)
    criterion = jam_criterion(scene)
    if criterion is None or not hasattr(criterion, "window"):
        raise SystemExit(f"{args.point}: the scene has no standstill test (run.jam_test)")
    sim = build_simulation(scene)
    sim.load_state_dict(checkpoint.arrays)
    detector = StandstillDetector(criterion, sim.state)  # type: ignore[arg-type]
    frictional = StandstillDetector(criterion, frictional_view(sim.state))  # type: ignore[arg-type]
    passed: int | None = None
    jammed: int | None = None
    strain0, time0, n = sim.state.strain, sim.state.time, sim.state.n_particles
    before = set(sim.state.contacts.keys.tolist())
    steps_sizes, changes = [], []
    cpu_start = time.process_time()
    for k in range(args.steps):
        sim.step()
        steps_sizes.append(sim.last_dt)
        now = set(sim.state.contacts.keys.tolist())
        changed = (now - before) | (before - now)
        if changed:
            pairs = sim.pairs
            keys = (pairs.i * n + pairs.j).tolist()
            gaps = dict(zip(keys, pairs.reduced_gap.tolist(), strict=True))
            shown = sorted(gaps.get(key, np.nan) for key in changed)
            changes.append((k, len(now - before), len(before - now), shown))
        before = now
        if detector.observe(sim.state) and jammed is None:
            jammed = k
        if args.frictional and passed is None:
            if frictional.observe(frictional_view(sim.state)):  # type: ignore[arg-type]
                passed = k
    record = detector.record
    print(
        f"{args.steps} steps from strain {strain0:.6g}: strain +{sim.state.strain - strain0:.3g},"
        f" time +{sim.state.time - time0:.4g} (step median {np.median(steps_sizes):.3g})"
    )
    print(
        f"restarts by cause {record.restarts}; longest still span {record.longest:.3g} over "
        f"{record.longest_steps} steps (period {record.longest_period}); "
        f"window {detector.window:.4g}"
    )
    print(f"steps by what set them: {sim.integrator.counters.set_by}")
    verdict = (
        "never passed"
        if jammed is None
        else (f"passed at step {jammed} with period {detector.period}")
    )
    print(f"the standstill test (cycles up to {criterion.cycle} steps): {verdict}")
    if args.record is not None:
        record_verdict(args.record, {
            "point_id": point_id, "strain_from": f"{strain0:.9g}",
            "time_from": f"{time0:.9g}", "steps": args.steps,
            "strain_change": f"{sim.state.strain - strain0:.3g}",
            "time_change": f"{sim.state.time - time0:.6g}",
            "verdict": "not passed" if jammed is None else "jammed",
            "passed_at_step": "" if jammed is None else jammed,
            "period": "" if detector.period is None else detector.period,
            "cycle": criterion.cycle, "window": f"{detector.window:.6g}",
            "cpu_s": f"{time.process_time() - cpu_start:.3g}",
            "reversal_floor": "" if args.reversal_floor is None else args.reversal_floor,
        })  # fmt: skip
    if args.frictional:
        seen = frictional.record
        verdict = "never passed" if passed is None else f"passed at step {passed}"
        print(f"frictional contacts only: {verdict}; restarts {seen.restarts}")
    print(f"steps with a contact made or broken: {len(changes)}")
    for k, made, broken, changed_gaps in changes[:SHOWN]:
        largest = max((abs(g) for g in changed_gaps), default=0.0)
        print(f"  step {k}: {made} made, {broken} broken, |gap| <= {largest:.2g} a_bar")


if __name__ == "__main__":
    main()
