"""List the public functions that no test executed, from a coverage JSON report.

Usage: ``python .ci/untested.py coverage.json``. Numba-compiled functions are
never traced by coverage (they run as machine code), so they are counted apart:
they are tested through the Python functions that call them.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path


def is_numba(module_name: str, qualified: str) -> bool:
    """Whether ``module_name.qualified`` is a numba dispatcher."""
    try:
        target = importlib.import_module(module_name)
        for part in qualified.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError):
        return False
    return type(target).__module__.startswith("numba")


def main(path: str) -> int:
    """Print the untested public functions of a coverage JSON report."""
    report = json.loads(Path(path).read_text())
    untested, compiled = [], 0
    for filename, data in sorted(report["files"].items()):
        module = filename.removesuffix(".py").replace("/", ".").removesuffix(".__init__")
        for name, region in data.get("functions", {}).items():
            if not name or any(part.startswith("_") for part in name.split(".")):
                continue
            if region["summary"]["covered_lines"] == 0 and region["summary"]["num_statements"]:
                if is_numba(module, name):
                    compiled += 1
                else:
                    untested.append(f"{module}.{name}")
    print(f"public functions never executed by the tests: {len(untested)}")
    for name in untested:
        print(f"  {name}")
    print(f"(plus {compiled} numba-compiled public functions, tested through their callers)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "coverage.json"))
