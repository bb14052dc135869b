"""How much memory a scene will need, checked against the machine's before a run starts.

The estimate is affine in the particle count N:

    bytes = FIXED_BYTES + N (PER_PARTICLE_BYTES + sparse bytes per particle)

where the sparse term counts when the scene assembles and factorises the 3N x 3N
resistance matrix (a ``lubrication`` model, or a contact ``dashpot``): the
matrix and its factor, CHOLMOD's (``solver: auto`` with cvxopt installed, or
``cholmod``; PARDISO's, ``pardiso``, is no larger) or SuperLU's, whose fill-in
is about twice larger. The coefficients
are upper envelopes of the peak resident memory that ``python -m
benchmarks.memory_estimate`` measures (the interpreter and libraries, the
packing build, the state and pair tables, the first steps with the matrix; its
docstring has the table). N comes from ``particles.n`` or, for a configuration
file, from its header (:func:`framework.configuration_files.configuration_size`).

``loopdem run`` and ``loopdem validate`` refuse a scene whose estimate exceeds
the machine's memory (the physical memory, or the cgroup limit when lower)
unless given ``--force``.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

from framework.config import LinearSpringContactConfig, SceneConfig
from framework.errors import ConfigError

#: interpreter, numpy, scipy, numba, pydantic, mcap, rerun, and numba compiling the
#: kernels on a first run (about 100 MiB more than loading them from its cache) [bytes]
FIXED_BYTES = 350 * 2**20
#: state, pair tables, contacts, packing build, observers' sample buffers [bytes per particle]
PER_PARTICLE_BYTES = 1_000
#: sparse resistance matrix and its CHOLMOD (or PARDISO) factor [bytes per particle]
PER_PARTICLE_CHOLMOD_BYTES = 11_000
#: the same with SciPy's SuperLU [bytes per particle]
PER_PARTICLE_SUPERLU_BYTES = 22_000


def particle_count(scene: SceneConfig) -> int:
    """N of a scene: ``particles.n``, or the header of its configuration file.

    Raises
    ------
    ConfigError
        When the configuration file is missing or its header unreadable (naming it).
    """
    if scene.particles.n is not None:
        return scene.particles.n
    from framework.configuration_files import configuration_size

    assert scene.particles.file is not None
    return configuration_size(scene.particles.file)


def uses_sparse_matrix(scene: SceneConfig) -> bool:
    """Whether the scene assembles the sparse resistance matrix (lubrication or a dashpot)."""
    for model in scene.models:
        if model.type == "lubrication":
            return True
        if isinstance(model, LinearSpringContactConfig) and model.dashpot is not None:
            return True
    return False


def estimate_bytes(scene: SceneConfig) -> int:
    """Estimated peak memory of a run of ``scene`` [bytes] (module docstring).

    Examples
    --------
    >>> from framework.config import parse_scene
    >>> scene = parse_scene({"particles": {"n": 1000, "area_fraction": 0.7},
    ...                      "control": {"type": "stress", "stress": 1.0},
    ...                      "models": [{"type": "stokes_drag"}], "run": {"strain": 1.0}})
    >>> round(estimate_bytes(scene) / 2**20)
    351
    """
    per_particle = PER_PARTICLE_BYTES
    if uses_sparse_matrix(scene):
        cholmod = scene.run.solver in ("cholmod", "pardiso") or (
            scene.run.solver == "auto" and importlib.util.find_spec("cvxopt") is not None
        )
        per_particle += PER_PARTICLE_CHOLMOD_BYTES if cholmod else PER_PARTICLE_SUPERLU_BYTES
    return FIXED_BYTES + particle_count(scene) * per_particle


def machine_bytes() -> int:
    """The memory this process can use [bytes]: physical memory, or a lower cgroup limit."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    for limit_file in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit_file).read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, int(text))
    return int(total)


def _gib(value: float) -> str:
    return f"{value / 2**30:.3g} GiB"


def check_memory(scene: SceneConfig, force: bool = False) -> int:
    """Refuse a scene whose estimate exceeds the machine's memory (unless ``force``).

    Parameters
    ----------
    scene : SceneConfig
        The scene.
    force : bool
        Only return the estimate.

    Returns
    -------
    int
        The estimate [bytes].

    Raises
    ------
    ConfigError
        Naming N, the estimate, the machine's memory and ``--force``.
    """
    estimate = estimate_bytes(scene)
    available = machine_bytes()
    if estimate > available and not force:
        sparse = " with the sparse resistance matrix" if uses_sparse_matrix(scene) else ""
        raise ConfigError(
            f"particles: {particle_count(scene)} particles{sparse} need about {_gib(estimate)} "
            f"of memory, more than this machine's {_gib(available)}; use fewer particles, or "
            "pass --force to try anyway"
        )
    return estimate
