"""Render the generated files (docs/api.md) from the one context, through the jinja2 templates.

The templates live with their backend (``backends/c/``, ``backends/numpy/``, ``backends/build/``) and the shared
ones (``_banner.jinja``, the audit report's) in ``templates/``; one environment loads them all by name.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import jinja2

from seca.files.escape import register_filters

CODEGEN_DIR = Path(__file__).resolve().parent
#: the shared templates (the banner, the audit report) and one folder per backend: C (and its build files), NumPy.
#: Template names are unique across them (a name is what the banner prints: "from templates/<name>").
TEMPLATE_DIRS: tuple[Path, ...] = (
    CODEGEN_DIR / "templates",
    CODEGEN_DIR / "backends" / "c",
    CODEGEN_DIR / "backends" / "numpy",
    CODEGEN_DIR / "backends" / "build",
)

#: output path -> template name
OUTPUTS: dict[str, str] = {
    "c/seca_controller.h": "seca_controller.h.jinja",
    "c/seca_monitors.h": "seca_monitors.h.jinja",
    "c/seca_controller.c": "seca_controller.c.jinja",
    "c/CMakeLists.txt": "CMakeLists.txt.jinja",
    "c/seca_controller.mk": "seca_controller.mk.jinja",
    "numpy/seca_controller.py": "seca_controller.py.jinja",
}


#: the audit entry of a context that went through no audit (the manifest records it as such)
NOT_AUDITED: dict[str, Any] = {"verdict": "not-run"}


def autoescaped(template_name: str | None) -> bool:
    """HTML templates (``*.html.jinja``) escape every expression; the others escape through the filters of
    files/escape.py (``|c_comment``, ``|cmake``, ``|make``, ``|py_comment``, ``|md``, ...)."""
    return template_name is not None and template_name.endswith((".html.jinja", ".htm.jinja"))


def template_environment() -> jinja2.Environment:
    environment = jinja2.Environment(
        loader=jinja2.ChoiceLoader([jinja2.FileSystemLoader(str(folder)) for folder in TEMPLATE_DIRS]),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=autoescaped,
    )
    return register_filters(environment)


def render_files(context: dict[str, Any]) -> dict[str, bytes]:
    """Every generated file (manifest included) as bytes, keyed by its path relative to the output folder.

    Outside text in ``context`` (``hardware_name``, the failed obligations of ``audit``) is escaped by the
    templates for each file's language; the manifest is JSON (:func:`json.dumps` escapes it).
    """
    context = {**context, "audit": context.get("audit", NOT_AUDITED)}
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
        "audit": context.get("audit", NOT_AUDITED),
    }
    return (json.dumps(document, indent=2, sort_keys=True) + "\n").encode("utf-8")
