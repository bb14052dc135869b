"""Extending a run to a later end strain (``loopdem run --resume DIR --strain S``).

A finished run ends on a step shortened to land on its end strain. Continued from
its final checkpoint to a later end ``S``, it is bit-identical to a fresh run to
``S`` when that end lies on the sample grid (a multiple of an observer's ``every``),
where the fresh run lands too; otherwise that one step differs, and the trajectory
from there on agrees with a fresh run only within the integrator's tolerance. An
interrupted run, continued to a new end, is bit-identical to a fresh run to it.

A sweep continues its points the same way from the points of its run to a smaller
``run.strain`` (:mod:`workflows.sweep.extend`), the scenes then differing in their
``name`` (the point id) too.
"""

from __future__ import annotations

from framework.checkpoint import END_KEYS, Checkpoint, scene_differences
from framework.config import SceneConfig, parse_scene
from framework.errors import ConfigError
from framework.observer import strain_tolerance


def on_sample_grid(scene: SceneConfig, strain: float) -> bool:
    """Whether ``strain`` is a multiple of the sampling interval of one of the scene's observers.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> scene = SimpleNamespace(observers=[SimpleNamespace(every=0.005)])
    >>> on_sample_grid(scene, 0.02), on_sample_grid(scene, 0.0212)
    (True, False)
    """
    for observer in scene.observers:
        every = float(observer.every)
        if abs(strain - round(strain / every) * every) <= strain_tolerance(strain):
            return True
    return False


def continuation_problem(
    scene: SceneConfig, checkpoint: Checkpoint, ignore: tuple[str, ...] = END_KEYS
) -> str | None:
    """Why the run of ``scene`` cannot continue from ``checkpoint``, or None when it can.

    It can when the checkpoint's scene differs from ``scene`` in the keys of
    ``ignore`` alone (by default the end strain) and its strain lies before the
    scene's end strain (``run.strain``).

    Parameters
    ----------
    scene : SceneConfig
        The scene to run.
    checkpoint : Checkpoint
        A checkpoint of a run to the same or a smaller end strain.
    ignore : tuple of str
        The dotted keys in which the two scenes may differ.

    Returns
    -------
    str or None
        The reason, fit to follow "not continued from it:"; None: it can continue.
    """
    changed = scene_differences(scene, checkpoint, ignore)
    if changed:
        return f"its scene differs in {', '.join(changed)}, not only in its end strain"
    end = scene.run.strain
    if end is None:
        return "this run's length is a time (run.time), not a strain"
    if not end > checkpoint.strain + strain_tolerance(checkpoint.strain):
        return (
            f"it reached strain {checkpoint.strain:.6g}, not less than the end strain "
            f"{end:.6g}: a run is extended, never cut back"
        )
    return None


def extend_scene(
    scene: SceneConfig, checkpoint: Checkpoint | None, strain: float
) -> tuple[SceneConfig, str]:
    """The run folder's scene with its end at ``strain``, and what the extension gives.

    Parameters
    ----------
    scene : SceneConfig
        The run folder's resolved scene.
    checkpoint : Checkpoint or None
        Its latest checkpoint (None: the run starts again from its scene).
    strain : float
        The new end strain (``--strain``).

    Returns
    -------
    (SceneConfig, str)
        The scene to run and one line for the user: whether the result is
        bit-identical to a fresh run to ``strain``, and if not, where it differs.

    Raises
    ------
    ConfigError
        For a run whose length is a time (``run.time``), or a new end not beyond the
        strain the run reached.
    """
    if scene.run.strain is None:
        raise ConfigError(
            "--strain: this run's length is a time (run.time), not a strain; start a new "
            "run with the strain it should reach"
        )
    reached = 0.0 if checkpoint is None else checkpoint.strain
    if not strain > reached + strain_tolerance(reached):
        raise ConfigError(
            f"--strain {strain:g}: the run has already reached strain {reached:.6g}; give a "
            "later end strain"
        )
    data = scene.model_dump(mode="json")
    data["run"]["strain"] = strain
    extended = parse_scene(data, "--strain")
    if checkpoint is None:
        return extended, f"running again from its start, to strain {strain:.6g}"
    if checkpoint.header.get("status") != "completed":
        return extended, (
            f"continuing the stopped run from strain {reached:.6g} to {strain:.6g}: "
            f"bit-identical to a fresh run to {strain:.6g}"
        )
    if on_sample_grid(scene, reached):
        return extended, (
            f"extending the finished run from strain {reached:.6g} to {strain:.6g}: its end "
            f"lies on the sample grid, so the result is bit-identical to a fresh run to "
            f"{strain:.6g}"
        )
    return extended, (
        f"extending the finished run from strain {reached:.6g} to {strain:.6g}: its end is "
        "not on the sample grid (a multiple of an observer's every), so its last step was "
        "shortened to land there; from that step on the result differs from a fresh run to "
        f"{strain:.6g} within the integrator's tolerance, not bit for bit"
    )
