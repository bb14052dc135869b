"""Reading run logs back: :func:`read_run` (a file, or a run folder with its segments).

The layout is described in :mod:`observers.log_format`. :func:`read_run` walks the
file once, in file order, with mcap's stream reader: it needs no summary or footer,
so it reads a file whose writer was killed up to the last complete record, drops
samples whose messages are not all there, and says so (:attr:`RunLog.complete`,
:attr:`RunLog.recovered`).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import InvalidMagic, McapError
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata
from mcap.stream_reader import CRCValidationError, StreamReader

from observers.log_format import (
    RAW_ENCODING,
    TOPIC_CONTACTS,
    TOPIC_CYCLES,
    TOPIC_FINE,
    TOPIC_LOOPS,
    TOPIC_PARTICLES,
    TOPIC_RHEOLOGY,
    TOPIC_RIGIDITY,
    TOPIC_RIGIDITY_LABELS,
    TOPIC_RUN,
    RunHeader,
    Sample,
    run_file,
)


# --- reading --------------------------------------------------------------------------
def _dtype_from_metadata(metadata: Mapping[str, str]) -> np.dtype:
    fields = json.loads(metadata["dtype"])
    return np.dtype([tuple(f[:2]) + ((tuple(f[2]),) if len(f) > 2 else ()) for f in fields])


def _columns(records: list[dict[str, Any]], integer_keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    keys: list[str] = []
    for record in records:
        keys.extend(k for k in record if k not in keys)
    columns = {}
    for key in keys:
        values = [record.get(key) for record in records]
        if key in integer_keys:
            columns[key] = np.array(values, dtype=np.int64)
        else:
            columns[key] = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    return columns


@dataclass(frozen=True)
class RunLog:
    """A run log read back by :func:`read_run`.

    Per-sample arrays are aligned: entry ``k`` of every column and list belongs to
    sample ``k`` (the ``k``-th complete sample in the file).

    Attributes
    ----------
    path : Path
        The file.
    header : RunHeader or None
        The ``/run`` message (None if the file was cut before it).
    rheology : dict[str, ndarray]
        ``/rheology`` as one array per key (``sample`` and ``step`` int64, the rest
        float64, NaN for ``null``).
    fine : dict[str, ndarray]
        ``/rheology/fine`` the same way (empty when not written).
    loops : dict[str, ndarray]
        ``/loops`` per sample, NaN for samples without loops.
    particles, contacts : list of ndarray
        ``/particles`` and ``/contacts`` rows of each sample.
    cycles : list of ndarray or None
        ``/loops/cycles`` rows of each sample (None without loops).
    metadata : dict[str, dict[str, str]]
        MCAP metadata records by name (``conventions``, ``versions``, and
        ``run_end`` once the run has ended).
    attachments : dict[str, bytes]
        Attachments by name (``scene.resolved.yaml``).
    complete : bool
        The writer finished the file (footer present).
    recovered : bool
        The file was not finished (killed writer, truncated copy): everything up to
        the last complete record was read, and only complete samples were kept.
    problem : str or None
        What stopped the reading of a recovered file.
    dropped_samples : int
        Samples with a ``/rheology`` record but missing arrays (not kept).
    superseded_samples : int
        Samples of an earlier segment logged after the checkpoint a later segment
        resumed from (redone by the resumed run, so not kept).
    rigidity : dict[str, ndarray]
        ``/rigidity`` per sample, NaN for samples without rigid clusters.
    rigidity_labels : list of ndarray or None
        ``/rigidity/labels`` rows of each sample (None without rigid clusters).
    """

    path: Path
    header: RunHeader | None
    rheology: dict[str, np.ndarray]
    fine: dict[str, np.ndarray]
    loops: dict[str, np.ndarray]
    particles: list[np.ndarray]
    contacts: list[np.ndarray]
    cycles: list[np.ndarray | None]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    complete: bool = True
    recovered: bool = False
    problem: str | None = None
    dropped_samples: int = 0
    superseded_samples: int = 0
    rigidity: dict[str, np.ndarray] = field(default_factory=dict)
    rigidity_labels: list[np.ndarray | None] = field(default_factory=list)

    @property
    def n_samples(self) -> int:
        """Number of complete samples."""
        return len(self.particles)

    @property
    def strain(self) -> np.ndarray:
        """Strain of each sample."""
        return self.rheology.get("strain", np.zeros(0))

    @property
    def status(self) -> str | None:
        """How the run ended (``"completed"``, ``"failed"``, ...); None if unknown."""
        return self.metadata.get("run_end", {}).get("status")

    @property
    def error(self) -> str:
        """Why the run stopped (``failed at strain 0.012 in observer Boom ...``), or ""."""
        return self.metadata.get("run_end", {}).get("error", "")

    def sample(self, k: int) -> Sample:
        """Sample ``k`` as a :class:`Sample` (what the loggers wrote).

        Parameters
        ----------
        k : int
            Sample position, ``0 <= k < n_samples``.

        Returns
        -------
        Sample
        """
        rheology = {key: values[k].item() for key, values in self.rheology.items()}
        cycles = self.cycles[k]
        loops = None
        if cycles is not None:
            loops = {key: values[k].item() for key, values in self.loops.items()}
        labels = self.rigidity_labels[k] if k < len(self.rigidity_labels) else None
        rigidity = None
        if labels is not None:
            rigidity = {key: values[k].item() for key, values in self.rigidity.items()}
        return Sample(
            index=int(rheology["sample"]),
            rheology=rheology,
            particles=self.particles[k],
            contacts=self.contacts[k],
            loops=loops,
            cycles=cycles,
            rigidity=rigidity,
            rigidity_labels=labels,
        )

    def samples(self) -> Iterator[Sample]:
        """Iterate over the samples in order."""
        for k in range(self.n_samples):
            yield self.sample(k)


def run_segments(directory: str | Path, filename: str = "run.mcap") -> list[Path]:
    """The segment files of a run folder in order: ``run.mcap``, ``run.run2.mcap``, ...

    A run continued with ``loopdem run --resume`` writes its log into the next
    segment (:func:`run_file`).
    """
    directory = Path(directory)
    segments = []
    k = 0
    while (path := run_file(directory, filename, k)).is_file():
        segments.append(path)
        k += 1
    return segments


def _join_columns(parts: list[dict[str, np.ndarray]], keep: list[np.ndarray]) -> dict:
    keys: list[str] = []
    for part in parts:
        keys.extend(k for k in part if k not in keys)
    out = {}
    for key in keys:
        pieces = []
        for part, mask in zip(parts, keep, strict=True):
            column = part.get(key)
            pieces.append(column[mask] if column is not None else np.full(mask.sum(), np.nan))
        out[key] = np.concatenate(pieces) if pieces else np.zeros(0)
    return out


def _join_segments(directory: Path, logs: list[RunLog]) -> RunLog:
    """One log from a run's segments, dropping samples a resumed segment repeats."""
    keep_rows = [np.ones(log.n_samples, dtype=bool) for log in logs]
    keep_fine = [np.ones(len(log.fine.get("step", ())), dtype=bool) for log in logs]
    for later, log in enumerate(logs[1:], start=1):
        start = log.header.start_step if log.header is not None else None
        if start is None:
            continue
        for k in range(later):  # samples after the checkpoint were redone by this segment
            if logs[k].n_samples:
                keep_rows[k] &= logs[k].rheology["step"] <= start
            if len(keep_fine[k]):
                keep_fine[k] &= logs[k].fine["step"] <= start

    def rows(attribute: str) -> list:
        return [
            item
            for log, keep in zip(logs, keep_rows, strict=True)
            for item, kept in zip(getattr(log, attribute), keep, strict=True)
            if kept
        ]

    return RunLog(
        path=directory,
        header=logs[0].header,
        rheology=_join_columns([log.rheology for log in logs], keep_rows),
        fine=_join_columns([log.fine for log in logs], keep_fine),
        loops=_join_columns([log.loops for log in logs], keep_rows),
        particles=rows("particles"),
        contacts=rows("contacts"),
        cycles=rows("cycles"),
        metadata=logs[-1].metadata,
        attachments=logs[0].attachments,
        complete=all(log.complete for log in logs),
        recovered=any(log.recovered for log in logs),
        problem=next((log.problem for log in reversed(logs) if log.problem), None),
        dropped_samples=sum(log.dropped_samples for log in logs),
        superseded_samples=sum(int((~keep).sum()) for keep in keep_rows),
        rigidity=_join_columns([log.rigidity for log in logs], keep_rows),
        rigidity_labels=rows("rigidity_labels"),
    )


def read_run(path: str | Path) -> RunLog:
    """Read a loopdem MCAP run log (a file, or a run folder with all its segments).

    Given a run folder, the segments ``run.mcap``, ``run.run2.mcap``, ... are read
    and joined: a segment written by a resumed run starts at the checkpoint's
    step, so the samples an earlier segment logged after that step (lost work
    of a killed run) are dropped and counted in ``superseded_samples``.
    """
    path = Path(path)
    if not path.is_dir():
        return read_run_file(path)
    segments = run_segments(path)
    if not segments:
        raise ValueError(
            f"{path}: no run.mcap in this folder; give a run folder with a log, or RUN.mcap"
        )
    logs = [read_run_file(segment) for segment in segments]
    return logs[0] if len(logs) == 1 else _join_segments(path, logs)


def read_run_file(path: str | Path) -> RunLog:
    """Read one loopdem MCAP file, also one whose writer was killed.

    The file is read once in file order with mcap's :class:`~mcap.stream_reader.StreamReader`
    (no summary or index needed; chunk CRCs checked). Reading an unfinished or
    truncated file stops at the first incomplete record (mcap raises ``EndOfFile``,
    or ``struct.error`` inside a fixed-size field, or a CRC error for a damaged
    chunk); what came before is kept, samples missing one of their messages are
    dropped, and :attr:`RunLog.recovered` is set.

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file.

    Returns
    -------
    RunLog
        Arrays per channel and the file's state.

    Raises
    ------
    ValueError
        If the file does not start with the MCAP magic (an empty or shorter file
        reads as a recovered file without samples).

    Examples
    --------
    >>> run = read_run("runs/quickstart/run.mcap")  # doctest: +SKIP
    >>> run.rheology["eta_r"], run.particles[-1]["position"], run.complete  # doctest: +SKIP
    """
    path = Path(path)
    channels: dict[int, Channel] = {}
    dtypes: dict[int, np.dtype] = {}
    by_topic: dict[str, dict[int, Any]] = {
        topic: {}
        for topic in (
            TOPIC_RUN,
            TOPIC_RHEOLOGY,
            TOPIC_FINE,
            TOPIC_LOOPS,
            TOPIC_PARTICLES,
            TOPIC_CONTACTS,
            TOPIC_CYCLES,
            TOPIC_RIGIDITY,
            TOPIC_RIGIDITY_LABELS,
        )
    }
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    complete = False
    started = False
    problem = None
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Header):
                    started = True
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    if record.message_encoding == RAW_ENCODING:
                        dtypes[record.id] = _dtype_from_metadata(record.metadata)
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if channel.topic not in by_topic:
                        continue
                    if record.channel_id in dtypes:
                        value: Any = np.frombuffer(record.data, dtype=dtypes[record.channel_id])
                    else:
                        value = json.loads(record.data)
                    by_topic[channel.topic][record.sequence] = value
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    attachments[record.name] = bytes(record.data)
                elif isinstance(record, Footer):
                    complete = True
        except (McapError, struct.error, CRCValidationError) as error:
            if isinstance(error, InvalidMagic) and not started:
                raise ValueError(f"{path}: not an MCAP file ({error})") from None
            problem = f"{type(error).__name__}: {error}"
            complete = False
    run_messages = by_topic[TOPIC_RUN]
    header = RunHeader.model_validate(run_messages[0]) if 0 in run_messages else None
    rheology, particles, contacts = (
        by_topic[TOPIC_RHEOLOGY],
        by_topic[TOPIC_PARTICLES],
        by_topic[TOPIC_CONTACTS],
    )
    loops, cycles = by_topic[TOPIC_LOOPS], by_topic[TOPIC_CYCLES]
    rigidity, labels = by_topic[TOPIC_RIGIDITY], by_topic[TOPIC_RIGIDITY_LABELS]
    intact = [
        s
        for s in sorted(rheology)
        if s in particles
        and s in contacts
        and ((s in loops) == (s in cycles))
        and ((s in rigidity) == (s in labels))
    ]
    fine = by_topic[TOPIC_FINE]
    return RunLog(
        path=path,
        header=header,
        rheology=_columns([rheology[s] for s in intact], ("sample", "step")),
        fine=_columns([fine[s] for s in sorted(fine)], ("sample", "step")),
        loops=_columns([loops.get(s, {}) for s in intact], ()),
        particles=[particles[s] for s in intact],
        contacts=[contacts[s] for s in intact],
        cycles=[cycles.get(s) for s in intact],
        metadata=metadata,
        attachments=attachments,
        complete=complete,
        recovered=not complete,
        problem=problem,
        dropped_samples=len(rheology) - len(intact),
        rigidity=_columns([rigidity.get(s, {}) for s in intact], ()),
        rigidity_labels=[labels.get(s) for s in intact],
    )
