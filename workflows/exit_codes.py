"""Exit codes of the ``loopdem`` command: one table for the CLI, the runner and the docs.

====  ==============================================================================
code  meaning
====  ==============================================================================
0     done
2     bad input: a scene, sweep or run folder, a command-line option, a file or
      folder that is missing, unreadable, unwritable or locked by another run or
      sweep (one on another host: take it over with ``--break-lock``). Nothing
      ran; a folder that existed is left as it was, none is created
3     numerical failure (non-finite values, overlap beyond ``run.overlap_limit``, a
      matrix that cannot be factorised); for ``loopdem sweep``: a point failed
4     jammed: a stress-controlled run stopped flowing (``run.jam_viscosity``,
      :mod:`framework.jamming`); a result, with a final sample and checkpoint
5     an observer raised: the run stopped cleanly (every log closed at the same
      last sample, status "failed at strain X in observer NAME"); resume after
      fixing it
6     undecided (creeping): the run spent its budget (``run.budget_steps``,
      ``run.budget_cpu_minutes``) before it reached its length or passed the jam
      test; a result, with a final sample and checkpoint
70    internal error: a bug in loopdem (the message asks for ``--debug`` and a report)
74    a write failed while running (no space, read-only, quota: the message names
      the folder, the file and the cause), or out of memory; what was written before
      is intact (no temporary files); resume after freeing space
75    wall-clock limit (``--walltime``) reached; continue with ``--resume``
130   SIGINT (Ctrl-C); continue with ``--resume``
141   the output pipe was closed (``loopdem info RUN | head``); nothing more printed
143   SIGTERM (what batch schedulers send first); continue with ``--resume``
====  ==============================================================================
"""

from __future__ import annotations

EXIT_DONE = 0
EXIT_BAD_INPUT = 2
EXIT_NUMERICAL = 3
EXIT_JAMMED = 4
EXIT_OBSERVER = 5
EXIT_UNDECIDED = 6
EXIT_INTERNAL = 70
EXIT_IO = 74
EXIT_WALLTIME = 75
EXIT_SIGINT = 130
EXIT_BROKEN_PIPE = 141
EXIT_SIGTERM = 143
