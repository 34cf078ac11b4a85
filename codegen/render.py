"""Render the generated files (docs/api.md) from the one context, through the jinja2 templates."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import jinja2

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"

#: output path -> template name
OUTPUTS: dict[str, str] = {
    "c/seca_controller.h": "seca_controller.h.jinja",
    "c/seca_controller.c": "seca_controller.c.jinja",
    "c/CMakeLists.txt": "CMakeLists.txt.jinja",
    "c/seca_controller.mk": "seca_controller.mk.jinja",
    "numpy/seca_controller.py": "seca_controller.py.jinja",
}


def template_environment() -> jinja2.Environment:
    from seca import templates  # the installed location of templates/

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(Path(templates.__file__).parent)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def render_files(context: dict[str, Any]) -> dict[str, bytes]:
    """Every generated file (manifest included) as bytes, keyed by its path relative to the output folder."""
    environment = template_environment()
    files = {path: environment.get_template(name).render(ctx=context).encode("utf-8")
             for path, name in OUTPUTS.items()}
    files["manifest.json"] = manifest(context, files)
    return files


def manifest(context: dict[str, Any], files: dict[str, bytes]) -> bytes:
    """manifest.json: versions, the hardware hash, precision, every file's sha256, the checks and verdicts."""
    document = {
        "generator": context["generator"],
        "generator_version": context["generator_version"],
        "tools": context["tools"],
        "hardware": {"name": context["hardware_name"], "sha256": context["hardware_sha256"]},
        "precision": context["precision"],
        "files": {path: hashlib.sha256(data).hexdigest() for path, data in sorted(files.items())},
        "hardware_checks": context["checks"],
        "audit": context.get("audit", {"verdict": "not-run"}),
    }
    return (json.dumps(document, indent=2, sort_keys=True) + "\n").encode("utf-8")
