"""MISRA C:2012 on the generated C: cppcheck's MISRA addon, checked against the deviation list docs/misra.md.

Every finding is keyed by (rule, where): ``where`` is the function whose body holds the line in
seca_controller.c, or ``seca_controller.h``. docs/misra.md has one row per key with the number of findings it
permits; a finding outside the list, or more findings than a row permits, fails the test, so a new violation is
caught in review instead of being filed silently. A row that no longer matches anything fails too (the list stays
exact). Both precisions are checked; a row permits the larger count of the two.
"""

from __future__ import annotations

import re
import subprocess
from collections import Counter
from pathlib import Path

import pytest

import support
from conftest import require_tool

DEVIATIONS = support.paths.REPO_ROOT / "docs" / "misra.md"
#: | 10.3 | Required | `seca_ctrl_step` | 7 | ... in the deviation table
ROW = re.compile(r"^\|\s*(\d+\.\d+)\s*\|\s*(Mandatory|Required|Advisory)\s*\|\s*`([\w.]+)`\s*\|\s*(\d+)\s*\|")
#: a function definition of the generated C: starts at column 0, the name before the parameter list
DEFINITION = re.compile(r"^[A-Za-z_][\w \*]*?\b(\w+)\s*\([^;]*$")


def documented_deviations(path: Path = DEVIATIONS) -> dict[tuple[str, str], tuple[str, int]]:
    """(rule, where) -> (category, findings permitted), from the table of docs/misra.md."""
    rows = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        match = ROW.match(line)
        if match:
            rule, category, where, count = match.groups()
            rows[(rule, where)] = (category, int(count))
    return rows


def enclosing(source: list[str], line: int) -> str:
    """The function whose definition precedes ``line`` (1-based) in the generated C."""
    for text in reversed(source[:line]):
        match = DEFINITION.match(text)
        if match and not text.startswith(("#", " ", "\t", "}")):
            return match.group(1)
    return "file scope"


def misra_findings(c_file: Path) -> Counter[tuple[str, str]]:
    """cppcheck --addon=misra on one translation unit: (rule, where) -> count."""
    cppcheck = require_tool("cppcheck")
    command = [cppcheck, "--addon=misra", "--std=c99", "--language=c", "-q", "--error-exitcode=0",
               f"-I{c_file.parent}", "--suppress=missingIncludeSystem", "--template={file}\t{line}\t{id}",
               str(c_file)]
    result = subprocess.run(command, capture_output=True, text=True, check=False, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    found: Counter[tuple[str, str]] = Counter()
    sources: dict[str, list[str]] = {}
    for line in result.stderr.splitlines():
        fields = line.split("\t")
        if len(fields) != 3:
            assert not line.strip(), f"unexpected cppcheck output: {line}"
            continue
        file, number, identifier = fields
        assert identifier.startswith("misra-c2012-"), f"cppcheck reports {identifier} (not a MISRA rule): {line}"
        path = Path(file)
        if path.suffix == ".h":
            where = path.name
        else:
            lines = sources.setdefault(file, path.read_text(encoding="utf-8").splitlines())
            where = enclosing(lines, int(number))
        found[(identifier.removeprefix("misra-c2012-"), where)] += 1
    return found


@pytest.fixture(scope="module")
def findings(generated) -> dict[str, Counter[tuple[str, str]]]:
    return {precision: misra_findings(generated("seca_reference.toml", precision) / "c" / "seca_controller.c")
            for precision in ("double", "float")}


def test_every_misra_finding_is_a_documented_deviation(findings) -> None:
    permitted = documented_deviations()
    for precision, found in findings.items():
        beyond = {key: count for key, count in found.items() if count > permitted.get(key, ("", 0))[1]}
        assert not beyond, f"{precision}: MISRA findings not in docs/misra.md (rule, where): found {beyond}, " \
                           f"permitted {[(k, permitted.get(k)) for k in beyond]}"


def test_the_deviation_list_has_no_stale_rows(findings) -> None:
    permitted = documented_deviations()
    assert permitted, "no deviation rows read from docs/misra.md: the table format changed"
    largest = {key: max(found[key] for found in findings.values()) for key in permitted}
    stale = {key: (permitted[key][1], largest[key]) for key in permitted if largest[key] != permitted[key][1]}
    assert not stale, f"rows of docs/misra.md whose count differs from the findings (permitted, found): {stale}"


def test_misra_check_can_fail(generated, tmp_path: Path) -> None:
    """A function added to the generated C with a non-Boolean controlling expression (Rule 14.4, required) and
    two returns (15.5) is reported under its own name, outside the list."""
    folder = generated("seca_reference.toml", "float") / "c"
    copy = tmp_path / "seca_controller.c"
    copy.write_text(folder.joinpath("seca_controller.c").read_text(encoding="utf-8")
                    + "\nint seca_injected(int x);\nint seca_injected(int x)\n{\n    if (x) {\n        return 1;\n"
                    "    }\n    return 0;\n}\n", encoding="utf-8")
    (tmp_path / "seca_controller.h").write_text(folder.joinpath("seca_controller.h").read_text(encoding="utf-8"))
    found = misra_findings(copy)
    assert found[("14.4", "seca_injected")] == 1 and found[("15.5", "seca_injected")] == 1
    assert ("14.4", "seca_injected") not in documented_deviations()


def rule_key(key: tuple[str, str]) -> tuple[int, int, str]:
    major, minor = key[0].split(".")
    return int(major), int(minor), key[1]


if __name__ == "__main__":  # the findings of a generated C file as rows of docs/misra.md (reason, guard to fill)
    import sys

    permitted = documented_deviations()
    for key, count in sorted(misra_findings(Path(sys.argv[1])).items(), key=lambda item: rule_key(item[0])):
        category = permitted.get(key, ("?",))[0]
        print(f"| {key[0]} | {category} | `{key[1]}` | {count} | | |")
