"""The catalogue of bad inputs and faults (benchmarks/bad_inputs.py): every case as promised.

Slow tier: the cases run the real command in fresh folders (about 6 minutes on 2 cores).
"""

from __future__ import annotations

import pytest

from benchmarks.bad_inputs import CASES


@pytest.mark.slow
@pytest.mark.parametrize(("name", "case"), CASES, ids=[name for name, _ in CASES])
def test_a_catalogue_case_ends_as_documented(name, case, tmp_path):
    outcome = case(tmp_path)
    assert outcome.ok, f"{name}: exit {outcome.code}, {outcome.line!r}, files {outcome.files}"
