"""Print the runtime dependencies of pyproject.toml pinned to their declared minimum versions
(``>=X`` and ``~=X`` become ``==X``), as pip constraints for `make test-min`."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

root = Path(__file__).resolve().parents[1]
deps = tomllib.loads((root / "pyproject.toml").read_text())["project"]["dependencies"]
for dep in deps:
    req, _, marker = dep.partition(";")
    m = re.fullmatch(r"\s*([A-Za-z0-9_.-]+)\s*(?:>=|~=)\s*([0-9][0-9.]*)\s*", req)
    if not m:
        sys.exit(f"error: pyproject.toml: cannot read a minimum version from {dep!r}")
    print(f"{m.group(1)}=={m.group(2)}" + (f" ;{marker}" if marker else ""))
