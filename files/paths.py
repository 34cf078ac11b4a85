"""Where the repository's default inputs and outputs are (the README's commands rely on these)."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
REFERENCE_HARDWARE = REPO_ROOT / "examples" / "hardware" / "seca_reference.toml"
GENERATED_DIR = REPO_ROOT / "generated"
