"""One unit of a sweep, to rerun alone: its hardware file and scenario files (`seca sweep --unit N --export DIR`)
and the `seca simulate` commands that rerun it.
"""

from __future__ import annotations

import hashlib
import json
import shlex
from pathlib import Path
from typing import Any

import tomli_w

from seca.errors import OptionError
from seca.files.output import MARKER, write_folder
from seca.files.output import file_sha256 as sha256_file
from seca.simulation.batch.units import single_unit_hardware

#: scenario name in a sweep file -> the experiment of `seca simulate` that runs it
EXPERIMENTS = {"free_space": "free-space", "engagement": "engagement"}


def export_unit(spec: Any, unit: int, folder: Path) -> list[str]:
    """Write unit ``unit``'s hardware file and scenario files (``batch.single_unit_hardware``) into ``folder``,
    which follows the rule of every seca output folder (replaced only when new, empty or seca's own, atomically:
    :func:`seca.files.output.write_folder`); the ``seca simulate`` commands that rerun it (shell-quoted)."""

    if not 0 <= unit < int(spec.samples):
        raise OptionError("--unit", f"a unit of the sweep, 0 to {int(spec.samples) - 1}", f"got {unit}")
    text, scenarios = single_unit_hardware(spec, unit)
    hardware = f"unit-{unit}.toml"
    files = {hardware: text.encode("utf-8")}
    files.update({f"unit-{unit}-{name}.toml": tomli_w.dumps(document).encode("utf-8")
                  for name, document in scenarios.items()})
    manifest = {"generator": "seca", "kind": "sweep-unit", "unit": unit,
                "sweep_sha256": sha256_file(Path(spec.source)) if hasattr(spec, "source") else None,
                "files": {name: hashlib.sha256(data).hexdigest() for name, data in sorted(files.items())}}
    files[MARKER] = (json.dumps(manifest, indent=2) + "\n").encode("utf-8")
    write_folder(folder, files)
    return [" ".join(shlex.quote(part) for part in (
        "seca", "simulate", EXPERIMENTS[name], "--hardware", str(folder / hardware), "--scenario",
        str(folder / f"unit-{unit}-{name}.toml"))) for name in scenarios]
