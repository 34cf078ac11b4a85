"""`seca --version`: the package version, the pinned generator libraries and the git commit of a checkout.

Fast on purpose: it reads installed metadata (importlib.metadata) and imports neither SymPy nor CasADi.
"""

from __future__ import annotations

import os
import re
import subprocess
from importlib import metadata
from pathlib import Path

DISTRIBUTION = "seca-codegen"
#: the libraries whose versions the generated text depends on (pinned with == in pyproject.toml)
PINNED = ("sympy", "casadi", "jinja2")
GIT_TIMEOUT_S = 5.0
_PIN = re.compile(r"^\s*([A-Za-z0-9_.-]+)\s*==\s*([^;,\s]+)\s*(?:;.*)?$")


def installed_version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def pinned_versions() -> dict[str, str]:
    """``{library: version}`` of the ``==`` pins among the installed package's requirements."""
    try:
        requirements = metadata.requires(DISTRIBUTION) or []
    except metadata.PackageNotFoundError:
        return {}
    pins = {}
    for requirement in requirements:
        match = _PIN.match(requirement)
        if match and match.group(1).lower() in PINNED:
            pins[match.group(1).lower()] = match.group(2)
    return pins


def git_commit(folder: Path) -> str | None:
    """The commit checked out in the git work tree whose top level is ``folder``; None when ``folder`` is not
    the top of a checkout (e.g. an installed copy inside some other repository) or git is missing."""
    environment = {key: value for key, value in os.environ.items() if not key.startswith("GIT_")}
    try:
        result = subprocess.run(["git", "-C", str(folder), "rev-parse", "--show-toplevel", "HEAD"],
                                capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=False,
                                env=environment, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = result.stdout.split()
    if result.returncode != 0 or len(lines) != 2:
        return None
    toplevel, commit = lines
    try:
        same_folder = Path(toplevel).resolve() == folder.resolve()
    except OSError:
        return None
    return commit if same_folder and re.fullmatch(r"[0-9a-f]{40,64}", commit) else None


def version_text(folder: Path) -> str:
    """The lines `seca --version` prints; ``folder`` is the repository root a checkout would have."""
    lines = [f"seca {installed_version(DISTRIBUTION) or '(not installed: no package metadata)'}"]
    pins = pinned_versions()
    libraries = []
    for library in PINNED:
        installed = installed_version(library) or "not installed"
        pin = pins.get(library)
        note = "" if pin is None or pin == installed else f" (pinned {pin}: generated text may differ)"
        libraries.append(f"{library} {installed}{note}")
    lines.append(", ".join(libraries))
    commit = git_commit(folder)
    if commit is not None:
        lines.append(f"git commit {commit}")
    return "\n".join(lines)
