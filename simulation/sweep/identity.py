"""What a sweep's chunks depend on: the chunking of its units and its identity (the sha256 of the input files, the
seca version, the digest of the code that computes a unit's numbers of the plant (1)-(10)).

The output folder's manifest records the identity (:mod:`seca.simulation.sweep.store`); a rerun resumes only a
folder of the same identity, so chunks of two sweeps, or of two checkouts of seca, are never mixed.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from seca.files.output import file_sha256 as sha256_file
from seca.files.sources import update_with_sources
from seca.files.version import DISTRIBUTION, installed_version
from seca.simulation import backends

#: units per chunk (one Dask task, one Parquet file) unless --chunk-size says otherwise: large enough that the
#: batched plant's per-call cost is spread over many units, small enough that 10^4 units give ~50 tasks to share
#: among workers and a killed run loses little
DEFAULT_CHUNK_SIZE = 200
#: the largest --chunk-size: a batch keeps every unit's trajectories in memory (about 120 kB a unit for 1500
#: samples), so 10^4 units is about 1 GB on a worker
MAX_CHUNK_SIZE = 10_000


@dataclass(frozen=True)
class Chunking:
    """Units 0 .. samples-1 in consecutive chunks of ``chunk_size`` (the last one shorter)."""

    samples: int
    chunk_size: int

    def ranges(self) -> list[tuple[int, int]]:
        """(first unit, one past the last unit) of every chunk, in order."""
        return [(start, min(start + self.chunk_size, self.samples)) for start in range(0, self.samples,
                                                                                        self.chunk_size)]

    def as_json(self) -> dict[str, int]:
        return {"samples": self.samples, "chunk_size": self.chunk_size}


def seca_version() -> str:
    return installed_version(DISTRIBUTION) or "unknown"


def code_digest() -> str:
    """sha256 of the code that computes a unit's numbers: the generator's sources (``backends.generator_digest``:
    the pipeline and every layer below it) and the simulator's (simulation/, its sub-packages included). A changed
    checkout of the same version number has another digest, so its chunks are never mixed with older ones."""
    digest = hashlib.sha256(backends.generator_digest().encode())
    update_with_sources(digest, ("seca.simulation",))
    return digest.hexdigest()


@dataclass(frozen=True)
class Identity:
    """What a chunk's numbers depend on: the input files' sha256, the seca version and its code's digest, the
    chunking."""

    inputs: dict[str, str]
    version: str
    chunking: Chunking
    code: str = ""

    def as_json(self) -> dict[str, Any]:
        return {"inputs": dict(sorted(self.inputs.items())), "seca_version": self.version,
                "code_sha256": self.code, "chunking": self.chunking.as_json()}


def input_digests(sweep_path: Path, spec: Any) -> dict[str, str]:
    """sha256 of the sweep file and of every file it names that a unit's numbers depend on: the hardware file
    (``spec.hardware``) and the scenario files (``spec.scenario_files``; an inline scenario is in the sweep file)."""
    digests = {"sweep": sha256_file(sweep_path)}
    named: dict[str, Any] = {"hardware": getattr(spec, "hardware", None)}
    scenarios = getattr(spec, "scenario_files", None)
    if isinstance(scenarios, dict):
        named.update({f"scenario.{name}": value for name, value in scenarios.items()})
    for key, value in named.items():
        if isinstance(value, str | Path) and Path(value).is_file():
            digests[key] = sha256_file(Path(value))
    text = getattr(spec, "hardware_text", "")
    if isinstance(text, str) and text:  # the text the workers run (read when the sweep file was loaded)
        digests["hardware"] = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return digests
