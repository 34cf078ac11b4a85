"""Trust boundary (issue 10): a hostile hardware file name reaches every generated file only escaped.

Each template is rendered from the reference context with the name replaced by a hostile one (and, to cover
the ``--unaudited`` banner line, the same text as a failed obligation id), then checked by the tool that reads
that file: gcc (strict flags, double and float; the preprocessed tokens equal a benign name's), cmake
(configures, creates no PWNED), make (includes the fragment, creates no PWNED), Python (imports, defines the
same names), html.parser (the same elements and attributes as a benign report) and markdown-it (no raw HTML,
link or image). The ``*_can_fail`` tests replace one escape helper by the identity and show its check fails.
"""

from __future__ import annotations

import ast
import dataclasses
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from jinja2 import nodes
from markdown_it import MarkdownIt

import support
from seca.audit.rules import validate
from seca.audit.runner import AuditResult, run_audit
from seca.codegen import render
from seca.codegen.context import build_context
from seca.codegen.render import render_files
from seca.codegen.report import render_report
from seca.derivation.defaults import load_hardware
from seca.files import escape
from seca.hardware.file import Hardware

#: every template of seca: the shared ones, each backend's (render.TEMPLATE_DIRS) and the sweep report's
TEMPLATE_FOLDERS = (*render.TEMPLATE_DIRS, Path(__file__).resolve().parents[2] / "simulation" / "sweep" / "templates")
TEMPLATES = {path.name: path for folder in TEMPLATE_FOLDERS for path in folder.glob("*.jinja")}
BENIGN = "seca_reference.toml"
BENIGN_OBLIGATION = "theorem2.tau_q"
HOSTILE = {
    "cmake_command": "hw\nexecute_process(COMMAND touch PWNED)\n#.toml",
    "make_shell": "hw\n$(shell touch PWNED)\n#.toml",
    "c_comment_end": "x */ int pwn; /*.toml",
    "trigraph": "??/.toml",
    "trigraph_newline": "x??/\nint pwn;\n.toml",
    "html_element": "<img src=x onerror=alert(1)>.toml",
    "quotes_and_backslash": "a\"'`$(id)`\\.toml",
    "carriage_return": "hw\rexecute_process(COMMAND touch PWNED)\r$(shell touch PWNED)\r#.toml",
    "control_characters": "hw\x1b[31m\x07\x08\x0b\x0c\x7f\t.toml",
    "non_ascii": "kupplung_\u00e4\u00df_\u202e_\u2028_\U0001f600.toml",
    "cmake_brackets": "]]\n#[[ x ]] message(FATAL_ERROR pwned) #[[.toml",
    "cmake_references": "${CMAKE_COMMAND}$ENV{HOME}@PWNED@;x) \\n.toml",
    "make_continuation": "hw\\\n$(shell touch PWNED)\\",
    "python_statement": "hw\nPWNED = 1\n#.toml",
    "python_cookie": "# -*- coding: latin-1 -*-\n.toml",
    "python_docstring": '"""\nPWNED = 1\n""".toml',
    "html_comment": "--> <script>alert(1)</script> <!--.toml",
    "markdown_link": "[click](javascript:alert(1)) | cell | ![i](x) <b>x</b>.toml",
}


def seca_executable() -> str:
    """The `seca` console script of the running interpreter (falls back to the one on PATH)."""
    beside_python = Path(sys.executable).with_name("seca")
    return str(beside_python) if beside_python.exists() else "seca"


def tool(name: str) -> str:
    """The path of ``name``; a missing tool skips the test, or fails it in CI (``CI=true``)."""
    path = shutil.which(name)
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{name} is required in CI and is not installed")
        pytest.skip(f"{name} is not installed (see README: apt packages)")
    return path


@pytest.fixture(scope="module")
def reference() -> Hardware:
    return load_hardware(support.hardware_path(BENIGN))


@pytest.fixture(scope="module")
def contexts(reference: Hardware) -> dict[str, dict[str, Any]]:
    report = validate(reference)
    return {precision: build_context(reference, report, precision) for precision in ("double", "float")}


@pytest.fixture(scope="module")
def audit_result(reference: Hardware) -> AuditResult:
    return run_audit(reference, only_hardware=True, compare_print=False)


def rendered(context: dict[str, Any], name: str, obligation: str) -> dict[str, bytes]:
    """Every generated file with ``name`` as the hardware file's name and ``obligation`` failed (--unaudited)."""
    audit = {"verdict": "unaudited", "obligations": {obligation: "fail"}, "failures": {obligation: "forced"}}
    return render_files({**context, "hardware_name": name, "audit": audit})


def written(context: dict[str, Any], name: str, folder: Path, obligation: str | None = None) -> Path:
    for path, data in rendered(context, name, obligation if obligation is not None else name).items():
        (folder / path).parent.mkdir(parents=True, exist_ok=True)
        (folder / path).write_bytes(data)
    return folder


def no_pwned(root: Path) -> None:
    found = [str(p) for p in root.rglob("PWNED*")]
    assert not found, f"a command from the name ran: {found}"


# ---- the checks, one per reader ------------------------------------------------------------------------------

def preprocessed(path: Path, include: Path) -> str:
    """The C99 token stream of ``path`` (comments removed, trigraphs replaced, macros kept by -dD)."""
    command = [tool("gcc"), "-std=c99", "-E", "-P", "-dD", "-I", str(include), str(path)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    return result.stdout


def check_c(hostile: Path, benign: Path) -> None:
    """The C compiles with the strict flags and its tokens (header and source) equal the benign name's."""
    c_dir = hostile / "c"
    command = [tool("gcc"), *support.STRICT_FLAGS, "-c", str(c_dir / "seca_controller.c"), "-I", str(c_dir),
               "-o", str(hostile / "seca_controller.o")]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    for name in ("seca_controller.h", "seca_controller.c"):
        assert preprocessed(c_dir / name, c_dir) == preprocessed(benign / "c" / name, benign / "c"), name


def check_cmake(folder: Path) -> None:
    """``cmake -S c -B build`` configures and runs nothing from the name."""
    command = [tool("cmake"), "-S", str(folder / "c"), "-B", str(folder / "build")]
    result = subprocess.run(command, capture_output=True, text=True, check=False, cwd=folder, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "pwned" not in (result.stdout + result.stderr).lower()
    no_pwned(folder)


#: variables of origin "file" that GNU make defines itself
MAKE_OWN = frozenset({"MAKEFLAGS", "CURDIR", "MAKEFILE_LIST", "SHELL", ".DEFAULT_GOAL"})


def check_make(folder: Path) -> None:
    """A makefile that includes the fragment runs, defines only SECA_CONTROLLER_* variables, and runs nothing."""
    makefile = folder / "Makefile"
    makefile.write_text(f"include {folder / 'c' / 'seca_controller.mk'}\nall:\n"
                        "\t@echo $(foreach v,$(.VARIABLES),$(if $(filter file,$(origin $v)),$v))\n"
                        "\t@echo $(SECA_CONTROLLER_SRCS) $(SECA_CONTROLLER_PRECISION)\n")
    result = subprocess.run([tool("make"), "-f", str(makefile), "all"], capture_output=True, text=True,
                            check=False, cwd=folder, timeout=60)
    assert result.returncode == 0, result.stderr
    defined, values = result.stdout.splitlines()
    fragment = set(defined.split()) - MAKE_OWN
    assert fragment and all(v.startswith("SECA_CONTROLLER_") for v in fragment), defined
    assert values.split() == [str(folder / "c" / "seca_controller.c"), "double"]
    no_pwned(folder)


def module_names(path: Path) -> set[str]:
    module = support.load_module(path, "seca_hostile")
    return {name for name in vars(module) if not name.startswith("__")}


def check_numpy(hostile: Path, benign: Path) -> None:
    """The NumPy module imports, defines the same names as the benign one, and its docstring is intact."""
    path = hostile / "numpy" / "seca_controller.py"
    assert module_names(path) == module_names(benign / "numpy" / "seca_controller.py")
    module = support.load_module(path, "seca_hostile")
    assert module.UNAUDITED is True and module.AUDIT_VERDICT == "unaudited"
    assert ast.get_docstring(ast.parse(path.read_text())) == ast.get_docstring(
        ast.parse((benign / "numpy" / "seca_controller.py").read_text()))


class Markup(HTMLParser):
    """Every start tag with its attributes, in document order, and the text of <title>."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, tuple[tuple[str, str | None], ...]]] = []
        self.comments: list[str] = []
        self.title = ""
        self._in_title = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, tuple(attrs)))
        self._in_title = tag == "title"

    def handle_endtag(self, tag: str) -> None:
        self._in_title = False

    def handle_data(self, data: str) -> None:
        if self._in_title:
            self.title += data

    def handle_comment(self, data: str) -> None:
        self.comments.append(data)


def parsed(html: str) -> Markup:
    parser = Markup()
    parser.feed(html)
    parser.close()
    return parser


def report(result: AuditResult, name: str, suffix: str, tmp_path: Path) -> str:
    hostile = dataclasses.replace(result, hardware=dataclasses.replace(result.hardware, source_name=name))
    return render_report(hostile, tmp_path / f"audit{suffix}")


def check_html(result: AuditResult, name: str, tmp_path: Path) -> None:
    """The same elements and attributes as a benign report, no comment, and the title shows the name losslessly."""
    hostile, benign = (parsed(report(result, n, ".html", tmp_path)) for n in (name, BENIGN))
    assert hostile.tags == benign.tags
    assert hostile.comments == benign.comments
    shown = hostile.title.removeprefix("seca audit: ")
    assert ast.literal_eval(shown) == name, "the title's literal does not decode to the file name"


def markdown_tokens(text: str) -> list[str]:
    """Every block and inline token type of a CommonMark + tables parse."""
    parser = MarkdownIt("commonmark").enable("table")
    types = []
    for token in parser.parse(text):
        types.append(token.type)
        types.extend(child.type for child in token.children or [])
    return types


def check_markdown(result: AuditResult, name: str, tmp_path: Path) -> None:
    """No raw HTML, link or image from the name: the token types equal the benign report's."""
    hostile = markdown_tokens(report(result, name, ".md", tmp_path))
    assert not {"html_inline", "html_block", "link_open", "image"} & set(hostile)
    assert hostile == markdown_tokens(report(result, BENIGN, ".md", tmp_path))


# ---- every hostile name against every generated file ---------------------------------------------------------

@pytest.fixture(scope="module")
def benign_folders(contexts: dict[str, dict[str, Any]], tmp_path_factory: pytest.TempPathFactory
                   ) -> dict[str, Path]:
    return {precision: written(context, BENIGN, tmp_path_factory.mktemp(f"benign-{precision}"), BENIGN_OBLIGATION)
            for precision, context in contexts.items()}


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", HOSTILE.values(), ids=HOSTILE.keys())
def test_c_compiles_with_the_same_tokens(contexts, benign_folders, name: str, precision: str,
                                         tmp_path: Path) -> None:
    check_c(written(contexts[precision], name, tmp_path, BENIGN_OBLIGATION), benign_folders[precision])
    # the failed obligation's line of the banner is escaped as well
    check_c(written(contexts[precision], BENIGN, tmp_path / "id", name), benign_folders[precision])


@pytest.mark.parametrize("name", HOSTILE.values(), ids=HOSTILE.keys())
def test_cmake_and_make_run_nothing_from_the_name(contexts, name: str, tmp_path: Path) -> None:
    folder = written(contexts["double"], name, tmp_path)
    check_cmake(folder)
    check_make(folder)


@pytest.mark.parametrize("name", HOSTILE.values(), ids=HOSTILE.keys())
def test_numpy_module_defines_the_same_names(contexts, benign_folders, name: str, tmp_path: Path) -> None:
    check_numpy(written(contexts["double"], name, tmp_path), benign_folders["double"])


@pytest.mark.parametrize("name", HOSTILE.values(), ids=HOSTILE.keys())
def test_reports_hold_no_markup_from_the_name(audit_result, name: str, tmp_path: Path) -> None:
    check_html(audit_result, name, tmp_path)
    check_markdown(audit_result, name, tmp_path)


def test_manifest_keeps_the_name_as_json(contexts) -> None:
    import json

    name = HOSTILE["cmake_command"] + HOSTILE["non_ascii"]
    document = rendered(contexts["double"], name, name)["manifest.json"]
    assert document.isascii() and json.loads(document)["hardware"]["name"] == name


def test_seca_generate_with_a_hostile_file_name(tmp_path: Path) -> None:
    """End to end: the name comes from the file system through `seca generate` into CMake and make."""
    name = "hw\nexecute_process(COMMAND touch PWNED)\n$(shell touch PWNED)\n#<img src=x>.toml"
    hardware = tmp_path / name
    hardware.write_bytes(support.hardware_path(BENIGN).read_bytes())
    out = tmp_path / "out"
    result = subprocess.run([seca_executable(), "generate", "--hardware", str(hardware), "--out", str(out)],
                            capture_output=True, text=True, timeout=300, check=False, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    banner = (out / "c" / "CMakeLists.txt").read_text().splitlines()[2]
    assert banner.startswith('# Hardware: "hw\\x0aexecute_process\\x28COMMAND touch PWNED\\x29\\x0a')
    check_cmake(out)
    check_make(out)
    no_pwned(tmp_path)


# ---- each check fails when its escape helper is the identity -------------------------------------------------

def identity(monkeypatch: pytest.MonkeyPatch, *helpers: str) -> None:
    for helper in helpers:
        monkeypatch.setitem(escape.FILTERS, helper, lambda text: text)


def test_c_check_can_fail(contexts, benign_folders, monkeypatch, tmp_path: Path) -> None:
    identity(monkeypatch, "c_comment")
    for key in ("c_comment_end", "trigraph_newline"):
        with pytest.raises(AssertionError):
            check_c(written(contexts["double"], HOSTILE[key], tmp_path / key, BENIGN_OBLIGATION),
                    benign_folders["double"])


def test_cmake_check_can_fail(contexts, monkeypatch, tmp_path: Path) -> None:
    identity(monkeypatch, "cmake")
    for key in ("cmake_command", "cmake_brackets"):
        with pytest.raises(AssertionError):
            check_cmake(written(contexts["double"], HOSTILE[key], tmp_path / key))


def test_make_check_can_fail(contexts, monkeypatch, tmp_path: Path) -> None:
    identity(monkeypatch, "make")
    for key in ("make_shell", "python_statement"):
        with pytest.raises(AssertionError):
            check_make(written(contexts["double"], HOSTILE[key], tmp_path / key))


def test_numpy_check_can_fail(contexts, benign_folders, monkeypatch, tmp_path: Path) -> None:
    identity(monkeypatch, "py_comment")
    for key in ("python_statement", "carriage_return"):
        with pytest.raises((AssertionError, SyntaxError)):
            check_numpy(written(contexts["double"], HOSTILE[key], tmp_path / key), benign_folders["double"])


def test_html_check_can_fail(audit_result, monkeypatch, tmp_path: Path) -> None:
    """Without the helper and without autoescape the name's element reaches the report, and the check sees it."""
    identity(monkeypatch, "html")
    monkeypatch.setattr(render, "autoescaped", lambda template_name: False)
    for key in ("html_element", "html_comment"):
        with pytest.raises(AssertionError):
            check_html(audit_result, HOSTILE[key], tmp_path)


def test_html_autoescape_alone_keeps_markup_out(audit_result, monkeypatch, tmp_path: Path) -> None:
    """The helper is the second line: with it the identity, autoescape still keeps every element out."""
    identity(monkeypatch, "html")
    hostile = parsed(report(audit_result, HOSTILE["html_element"], ".html", tmp_path))
    assert hostile.tags == parsed(report(audit_result, BENIGN, ".html", tmp_path)).tags


def test_markdown_check_can_fail(audit_result, monkeypatch, tmp_path: Path) -> None:
    identity(monkeypatch, "md")
    for key in ("html_element", "markdown_link"):
        with pytest.raises(AssertionError):
            check_markdown(audit_result, HOSTILE[key], tmp_path)


# ---- the helpers on their own, read back by the language that reads them -------------------------------------

@pytest.mark.parametrize("name", HOSTILE.values(), ids=HOSTILE.keys())
def test_literal_is_ascii_and_decodes_to_the_text(name: str) -> None:
    literal = escape.ascii_literal(name)
    assert literal.isascii() and literal.isprintable()
    assert re.fullmatch(r'"([A-Za-z0-9_.+, -]|\\x[0-9a-f]{2}|\\u[0-9a-f]{4}|\\U[0-9a-f]{8})*"', literal)
    assert ast.literal_eval(literal) == name
    assert ast.literal_eval(escape.py_string(name)) == name
    assert ast.literal_eval('""" ' + escape.py_docstring(name) + ' """') == f" {literal} "


def test_c_string_literal_reads_back(tmp_path: Path) -> None:
    """gcc reads each c_string literal back as the UTF-8 bytes of the text (octal escapes, no trigraph)."""
    names = list(HOSTILE.values())
    source = tmp_path / "strings.c"
    source.write_text("#include <stdio.h>\nstatic const char *const names[] = {\n"
                      + "".join(f"    {escape.c_string(n)},\n" for n in names)
                      + "};\nint main(void)\n{\n    size_t i;\n"
                      "    for (i = 0; i < sizeof names / sizeof names[0]; ++i) {\n"
                      "        fputs(names[i], stdout);\n        fputc('\\0', stdout);\n    }\n    return 0;\n}\n")
    program = tmp_path / "strings"
    command = [tool("gcc"), *support.STRICT_FLAGS, str(source), "-o", str(program)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    output = subprocess.run([str(program)], capture_output=True, check=True).stdout
    assert output.split(b"\0")[:-1] == [n.encode("utf-8") for n in names]


def test_cmake_string_and_make_value_read_back(tmp_path: Path) -> None:
    """CMake's quoted argument and make's variable value hold the literal itself, and run nothing."""
    names = list(HOSTILE.values())
    script = tmp_path / "values.cmake"
    script.write_text("".join(f"set(V {escape.cmake_string(n)})\nmessage(\"${{V}}\")\n" for n in names))
    result = subprocess.run([tool("cmake"), "-P", str(script)], capture_output=True, text=True, check=False,
                            cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stderr.splitlines() == [escape.ascii_literal(n) for n in names]
    makefile = tmp_path / "Makefile"
    makefile.write_text("".join(f"V{i} := {escape.make_value(n)}\n" for i, n in enumerate(names))
                        + "all:\n" + "".join(f"\t@echo '$(V{i})'\n" for i in range(len(names))))
    result = subprocess.run([tool("make"), "-f", str(makefile), "all"], capture_output=True, text=True,
                            check=False, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [escape.ascii_literal(n) for n in names]
    no_pwned(tmp_path)


# ---- no template prints outside text without a helper --------------------------------------------------------

#: context entries that hold text from outside seca (the hardware file's name, obligation ids of the audit)
OUTSIDE_TEXT = frozenset({"hardware_name", "failures"})


def unescaped_outside_text(source: str) -> list[str]:
    """Every ``{{ ... }}`` of ``source`` that reads outside text (directly or through a loop variable) and is
    not the argument of an escape filter."""
    environment = render.template_environment()
    tree = environment.parse(source)
    tainted = set(OUTSIDE_TEXT)
    for loop in tree.find_all(nodes.For):
        iterated = [loop.iter, *loop.iter.find_all((nodes.Getattr, nodes.Name))]
        if any((getattr(n, "attr", None) or getattr(n, "name", None)) in tainted for n in iterated):
            tainted |= {n.name for n in [loop.target, *loop.target.find_all(nodes.Name)] if isinstance(n, nodes.Name)}
    found = []
    for output in tree.find_all(nodes.Output):
        for node in output.nodes:
            if isinstance(node, nodes.TemplateData):
                continue
            escaped = isinstance(node, nodes.Filter) and node.name in {*escape.FILTERS, "escape_for"}
            reads = {getattr(n, "attr", None) or getattr(n, "name", None)
                     for n in [node, *node.find_all((nodes.Getattr, nodes.Name))]}
            if reads & tainted and not escaped:
                found.append(f"line {node.lineno}")
    return found


@pytest.mark.parametrize("template", sorted(TEMPLATES))
def test_no_template_prints_outside_text_unescaped(template: str) -> None:
    assert unescaped_outside_text(TEMPLATES[template].read_text()) == []


def test_template_guard_can_fail() -> None:
    assert unescaped_outside_text("# {{ ctx.hardware_name }}\n") == ["line 1"]
    assert unescaped_outside_text("{% for id in ctx.audit.failures %}{{ id }}{% endfor %}") == ["line 1"]
    assert unescaped_outside_text("# {{ ctx.hardware_name | upper }}\n") == ["line 1"]
    assert unescaped_outside_text("# {{ ctx.hardware_name | cmake }}\n") == []


def test_markdown_cell_stays_one_cell() -> None:
    """A name in a table cell (md_cell) leaves the table's cells and tokens as a benign name's."""
    def table(cell: str) -> list[str]:
        return markdown_tokens(f"| a | b |\n|---|---|\n| {cell} | x |\n")

    benign = table(escape.md_cell(BENIGN))
    for name in HOSTILE.values():
        assert table(escape.md_cell(name)) == benign, name
    assert table(HOSTILE["markdown_link"]) != benign
