"""Invalid hardware files are refused (SPEC §2): the right key, the rule in the message, the output untouched.

Every invalid file is the reference file with one edit (a value rewritten, a line removed, a line added). Each is
refused in-process by ``generate_files`` with a :class:`HardwareError` naming the key and the rule, and through
the real ``seca generate`` CLI, which must exit 2, name the key on the first line of stderr and leave a previously
generated output folder exactly as it was (paths, bytes, modes, mtimes, and no hidden staging siblings).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from seca import paths
from seca.codegen.generate import generate_files
from seca.hardware import HardwareError, implausible_allowed, load_hardware, parse_hardware
from seca.validation import validate

REFERENCE_TEXT = paths.REFERENCE_HARDWARE.read_text(encoding="utf-8")
REFERENCE = tomllib.loads(REFERENCE_TEXT)
CLI_TIMEOUT_S = 120
BAD_FILE_NAME = "bad_hardware.toml"
OUTPUT_NAME = "generated"


def seca_executable() -> str:
    """The `seca` console script of the running interpreter (falls back to the one on PATH)."""
    beside_python = Path(sys.executable).with_name("seca")
    return str(beside_python) if beside_python.exists() else "seca"


SECA = seca_executable()


# --- editing the reference text ---------------------------------------------------------------------------------

SECTION_HEADER = re.compile(r"^\s*\[([^\]]+)\]")


def _key_line_index(lines: list[str], section: str, key: str) -> int:
    """The index of the single ``key = ...`` line inside ``[section]``."""
    current = None
    found = []
    key_line = re.compile(rf"^\s*{re.escape(key)}\s*=")
    for index, line in enumerate(lines):
        header = SECTION_HEADER.match(line)
        if header:
            current = header.group(1).strip()
        elif current == section and key_line.match(line):
            found.append(index)
    assert len(found) == 1, f"expected one {key!r} line in [{section}], found {len(found)}"
    return found[0]


def set_value(text: str, section: str, key: str, toml_value: str) -> str:
    """Rewrite the ``key = value`` line of ``[section]`` to ``key = toml_value`` (``toml_value`` is TOML text)."""
    lines = text.splitlines(keepends=True)
    lines[_key_line_index(lines, section, key)] = f"{key} = {toml_value}\n"
    return "".join(lines)


def rename_key(text: str, section: str, old_key: str, new_key: str) -> str:
    """Rename a key of ``[section]``, keeping its value and comment."""
    lines = text.splitlines(keepends=True)
    index = _key_line_index(lines, section, old_key)
    lines[index] = re.sub(rf"^(\s*){re.escape(old_key)}", rf"\g<1>{new_key}", lines[index], count=1)
    return "".join(lines)


def remove_key(text: str, section: str, key: str) -> str:
    lines = text.splitlines(keepends=True)
    del lines[_key_line_index(lines, section, key)]
    return "".join(lines)


def add_line(text: str, section: str, line: str) -> str:
    """Insert ``line`` right after the ``[section]`` header."""
    lines = text.splitlines(keepends=True)
    (header_index,) = [i for i, existing in enumerate(lines)
                       if (m := SECTION_HEADER.match(existing)) and m.group(1).strip() == section]
    lines.insert(header_index + 1, line + "\n")
    return "".join(lines)


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def line_number_of(text: str, section: str, key: str) -> int:
    """1-based line number of ``key`` in ``[section]``."""
    return _key_line_index(text.splitlines(keepends=True), section, key) + 1


# --- numbers of the reference file, by hand ---------------------------------------------------------------------

def degrees_of(quantity: str) -> float:
    """``"20 deg"`` -> 20.0 (only the form used in the reference file)."""
    number, unit = quantity.split()
    assert unit == "deg"
    return float(number)


def self_locking_mu() -> float:
    """The friction coefficient at which xi(mu) = 2 r_p tan(alpha) - mu R_c reaches 0, from the file's numbers."""
    r_p = REFERENCE["plate"]["r_p"]
    alpha = math.radians(degrees_of(REFERENCE["plate"]["alpha"]))
    R_c = REFERENCE["clutch"]["R_c"]
    return 2.0 * r_p * math.tan(alpha) / R_c


def mechanical_pole_rate(motor: dict[str, float], J_a: float, N_g: float) -> float:
    """q / J_bar with q = k_t k_m / R_m + b_m and J_bar = J_m + J_a / N_g**2 (free-space reduced model)."""
    q = motor["k_t"] * motor["k_m"] / motor["R_m"] + motor["b_viscous"]
    J_bar = motor["J_m"] + J_a / N_g**2
    return q / J_bar


REFERENCE_MECHANICAL_RATE = mechanical_pole_rate(REFERENCE["motor"], REFERENCE["plate"]["J_a"],
                                                 REFERENCE["transmission"]["N_g"])
#: A1 needs (q / J_bar) / (R_m / L_m) <= 0.1: an inductance 10x past the limit
A1_BREAKING_L_m = 10.0 * 0.1 * REFERENCE["motor"]["R_m"] / REFERENCE_MECHANICAL_RATE
#: A2 needs max(q / J_bar, 1 / tau_q) / sqrt(k_a / J_a) <= 0.1; J_a = 2 gives ~0.72
A2_BREAKING_J_a = 2.0


# --- the invalid files ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Refusal:
    name: str
    text: str
    key: str  # the HardwareError.key expected; "{file}" stands for the bad file's name
    rule: str  # the HardwareError.rule expected
    message_fragments: tuple[str, ...] = ()  # further words the message must contain
    allow_implausible: bool = False  # run with --allow-implausible (to reach a physical rule past a range)

    def expected_key(self, file_name: str) -> str:
        return self.key.replace("{file}", file_name)


REFUSALS: tuple[Refusal, ...] = (
    Refusal("self-locking wedge", set_value(REFERENCE_TEXT, "clutch", "mu_max", repr(1.001 * self_locking_mu())),
            "clutch.mu_max", "xi(mu) = 2 r_p tan(alpha) - mu R_c > 0 on [mu_min, mu_max]", ("self-locks",)),
    Refusal("self-locking by a small pinion radius",
            set_value(REFERENCE_TEXT, "plate", "r_p", repr(0.999 * REFERENCE["plate"]["r_p"]
                                                          * REFERENCE["clutch"]["mu_max"] / self_locking_mu())),
            "clutch.mu_max", "xi(mu) = 2 r_p tan(alpha) - mu R_c > 0 on [mu_min, mu_max]", ("self-locks",)),
    Refusal("mass for an inductance", set_value(REFERENCE_TEXT, "motor", "L_m", '"0.3 kg"'),
            "motor.L_m", "unit dimension", ("0.3 kg", "[mass]")),
    Refusal("unparseable unit", set_value(REFERENCE_TEXT, "plate", "r_p", '"3 furlongz"'),
            "plate.r_p", "unit", ("furlongz",)),
    Refusal("string without a unit for a dimensional key", set_value(REFERENCE_TEXT, "motor", "R_m", '"0.6"'),
            "motor.R_m", "unit dimension", ("ohm",)),
    Refusal("typo in a key", rename_key(REFERENCE_TEXT, "motor", "R_m", "R_mm"),
            "motor.R_mm", "unknown key", ("did you mean 'R_m'",)),
    Refusal("added unknown key", add_line(REFERENCE_TEXT, "drive", "V_min = 0.0"),
            "drive.V_min", "unknown key", ("[drive]",)),
    Refusal("unknown section", replace_once(REFERENCE_TEXT, "[motor]", "[motr]"),
            "motr", "unknown key", ("unknown section [motr]", "did you mean 'motor'")),
    Refusal("added unknown section", REFERENCE_TEXT + "\n[gearbox]\nratio = 2.0\n",
            "gearbox", "unknown key", ("unknown section [gearbox]",)),
    Refusal("missing key", remove_key(REFERENCE_TEXT, "plate", "gap"), "plate.gap", "required", ("missing",)),
    Refusal("negative stiffness", set_value(REFERENCE_TEXT, "plate", "k_p", "-4.0e6"),
            "plate.k_p", "positive", ("> 0",)),
    Refusal("zero gear ratio", set_value(REFERENCE_TEXT, "transmission", "N_g", "0.0"),
            "transmission.N_g", "positive", ("> 0",)),
    Refusal("negative free stroke", set_value(REFERENCE_TEXT, "plate", "gap", '"-1 mm"'),
            "plate.gap", "nonnegative", (">= 0",)),
    Refusal("NaN", set_value(REFERENCE_TEXT, "motor", "R_m", "nan"), "motor.R_m", "finite", ("nan",)),
    Refusal("infinity", set_value(REFERENCE_TEXT, "transmission", "k_a", "inf"),
            "transmission.k_a", "finite", ("inf",)),
    Refusal("infinity through a unit", set_value(REFERENCE_TEXT, "plate", "J_a", '"1e400 kg m^2"'),
            "plate.J_a", "finite", ("inf",)),
    Refusal("mu_0 above mu_max", set_value(REFERENCE_TEXT, "clutch", "mu_0", "0.5"),
            "clutch.mu_0", "mu_min < mu_0 < mu_max", ("0.5",)),
    Refusal("mu_0 below mu_min", set_value(REFERENCE_TEXT, "clutch", "mu_0", "0.1"),
            "clutch.mu_0", "mu_min < mu_0 < mu_max", ("0.1",)),
    Refusal("mu_0 on mu_min", set_value(REFERENCE_TEXT, "clutch", "mu_0", repr(REFERENCE["clutch"]["mu_min"])),
            "clutch.mu_0", "mu_min < mu_0 < mu_max"),
    Refusal("mu_min above mu_max", set_value(REFERENCE_TEXT, "clutch", "mu_min", "0.5"),
            "clutch.mu_min", "mu_min < mu_max", ("0.5", "empty")),
    Refusal("wedge angle past 90 deg", set_value(REFERENCE_TEXT, "plate", "alpha", '"95 deg"'),
            "plate.alpha", "plausible range", ("95 deg", "[1, 80] deg", "--allow-implausible")),
    Refusal("wedge angle past 90 deg, implausible allowed", set_value(REFERENCE_TEXT, "plate", "alpha", '"95 deg"'),
            "plate.alpha", "0 < alpha < 90 deg", ("95 deg",), allow_implausible=True),
    Refusal("angle as a bare number of degrees", set_value(REFERENCE_TEXT, "plate", "alpha", "20"),
            "plate.alpha", "plausible range", ("1145.92 deg",)),
    Refusal("angle as a bare number of degrees, implausible allowed",
            set_value(REFERENCE_TEXT, "plate", "alpha", "20"), "plate.alpha", "0 < alpha < 90 deg",
            allow_implausible=True),
    Refusal("decimal comma", set_value(REFERENCE_TEXT, "plate", "gap", '"2,5 mm"'), "plate.gap", "decimal point",
            ("use a decimal point",)),
    Refusal("exponent tower", set_value(REFERENCE_TEXT, "controller", "T_s", '"9**9**9 s"'), "controller.T_s",
            "quantity syntax", ("9**9**9",)),
    Refusal("torque constant a hundredth of the back-EMF constant",
            set_value(REFERENCE_TEXT, "motor", "k_t", "0.0005"), "motor.k_t", "|k_t / k_m - 1| <= 0.05",
            ("k_t / k_m = 0.01",)),
    Refusal("static friction below Coulomb", set_value(REFERENCE_TEXT, "motor", "T_static", "0.01"),
            "motor.T_static", "T_static >= T_coulomb", ("Coulomb",)),
    Refusal("boolean value", set_value(REFERENCE_TEXT, "motor", "R_m", "true"), "motor.R_m", "type", ("bool",)),
    Refusal("array value", set_value(REFERENCE_TEXT, "drive", "V_max", "[12.0]"), "drive.V_max", "type",
            ("list",)),
    Refusal("TOML syntax error", set_value(REFERENCE_TEXT, "motor", "R_m", "= 0.6"),
            "{file}", "TOML syntax", (f"line {line_number_of(REFERENCE_TEXT, 'motor', 'R_m')}",)),
    Refusal("duplicated key", add_line(REFERENCE_TEXT, "motor", "L_m = 3.0e-4"), "{file}", "TOML syntax",
            ("Cannot overwrite",)),
    Refusal("A1 separation broken by a large inductance",
            set_value(REFERENCE_TEXT, "motor", "L_m", repr(A1_BREAKING_L_m)),
            "motor.L_m", "(q / J_bar) / (R_m / L_m) <= 0.1", ("A1 fails",)),
    Refusal("A2 separation broken by a heavy plate",
            set_value(REFERENCE_TEXT, "plate", "J_a", repr(A2_BREAKING_J_a)),
            "plate.J_a", "max(q / J_bar, 1 / tau_q) / sqrt(k_a / J_a) <= 0.1", ("A2 fails",)),
    Refusal("Q filter shorter than 5 samples",
            set_value(REFERENCE_TEXT, "controller", "T_s", repr(REFERENCE["controller"]["tau_q"] / 4.0)),
            "controller.tau_q", "tau_q / T_s >= 5", ("4 samples",)),
)
REFUSAL_IDS = [refusal.name.replace(" ", "-") for refusal in REFUSALS]


def write_hardware_file(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / BAD_FILE_NAME
    path.write_text(text, encoding="utf-8")
    return path


def test_the_editing_helpers_change_one_line_each() -> None:
    edited = set_value(REFERENCE_TEXT, "plate", "T_coulomb", "3.0")
    changed = [(a, b) for a, b in zip(REFERENCE_TEXT.splitlines(), edited.splitlines(), strict=True) if a != b]
    assert len(changed) == 1
    assert changed[0][0].startswith("T_coulomb = 2.0 ")
    assert changed[0][1] == "T_coulomb = 3.0"
    assert tomllib.loads(edited)["motor"]["T_coulomb"] == REFERENCE["motor"]["T_coulomb"]
    assert tomllib.loads(edited)["plate"]["T_coulomb"] == 3.0
    assert len(remove_key(REFERENCE_TEXT, "plate", "gap").splitlines()) == len(REFERENCE_TEXT.splitlines()) - 1


def test_the_reference_file_itself_is_accepted() -> None:
    generation = generate_files(paths.REFERENCE_HARDWARE)
    assert generation.report.passed


def test_at_least_fourteen_distinct_refusals() -> None:
    assert len(REFUSALS) >= 14
    assert len({(refusal.text, refusal.allow_implausible) for refusal in REFUSALS}) == len(REFUSALS)
    assert all(refusal.text != REFERENCE_TEXT for refusal in REFUSALS)


# --- in-process refusals ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("refusal", REFUSALS, ids=REFUSAL_IDS)
def test_generate_files_refuses_naming_key_and_rule(refusal: Refusal, tmp_path: Path) -> None:
    bad = write_hardware_file(tmp_path, refusal.text)
    with pytest.raises(HardwareError) as caught, implausible_allowed(refusal.allow_implausible):
        generate_files(bad)
    error = caught.value
    assert error.key == refusal.expected_key(bad.name)
    assert error.rule == refusal.rule
    message = str(error)
    assert message.startswith(f"{error.key}: ")
    assert f"(rule: {refusal.rule})" in message
    for fragment in refusal.message_fragments:
        assert fragment in message


def test_self_locking_threshold_is_where_the_file_says() -> None:
    """Just below the hand-computed mu at which xi = 0 the file passes (just above: the first REFUSALS case)."""
    mu_lock = self_locking_mu()
    assert mu_lock == pytest.approx(0.5823523748, rel=1e-9)  # 2 * 0.08 * tan(20 deg) / 0.10
    below = set_value(REFERENCE_TEXT, "clutch", "mu_max", repr(0.999 * mu_lock))
    report = validate(parse_hardware(below))
    (check,) = [c for c in report.checks if c.name == "no self-locking"]
    assert check.passed
    alpha = math.radians(degrees_of(REFERENCE["plate"]["alpha"]))
    xi_at_mu_max = 2 * REFERENCE["plate"]["r_p"] * math.tan(alpha) - 0.999 * mu_lock * REFERENCE["clutch"]["R_c"]
    assert check.value == pytest.approx(xi_at_mu_max, rel=1e-9)


def test_missing_hardware_file_is_refused_naming_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "no_such_hardware.toml"
    with pytest.raises(HardwareError) as caught:
        generate_files(missing)
    assert caught.value.key == str(missing)
    assert "not found" in str(caught.value)


# Values that pint's parser or float() reject with exceptions of their own, and a folder given as the file:
# each must still be a HardwareError naming the key (the CLI then exits 2 with one line, no traceback).
MALFORMED_VALUES = ('"1/0 ohm"', '"-"', '"(0.6 ohm"', "1" + "0" * 400)


@pytest.mark.parametrize("toml_value", MALFORMED_VALUES, ids=["division-by-zero", "lone-minus", "open-paren",
                                                             "huge-integer"])
def test_malformed_values_are_refused_as_hardware_errors(toml_value: str, tmp_path: Path) -> None:
    bad = write_hardware_file(tmp_path, set_value(REFERENCE_TEXT, "motor", "R_m", toml_value))
    with pytest.raises(HardwareError) as caught:
        generate_files(bad)
    assert caught.value.key == "motor.R_m"


def test_a_folder_as_hardware_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(HardwareError) as caught:
        generate_files(tmp_path)
    assert caught.value.key == str(tmp_path)


# --- accepted unit strings --------------------------------------------------------------------------------------

ACCEPTED_UNITS = (
    ("motor", "L_m", '"0.3 mH"', "L_m", 0.3 * 1e-3),
    ("plate", "k_p", '"4 kN/mm"', "k_p", 4.0 * 1e3 / 1e-3),
    ("plate", "alpha", '"20 deg"', "alpha", math.radians(20.0)),
    ("plate", "alpha", '"0.349065850398866 rad"', "alpha", 0.349065850398866),
    ("motor", "J_m", '"80 g cm^2"', "J_m", 80.0 * 1e-3 * (1e-2) ** 2),
    ("drive", "encoder_resolution", '"0.026 deg"', "encoder_resolution", 0.026 * math.pi / 180.0),
    ("plate", "gap", '"2 mm"', "gap", 2.0e-3),
    ("motor", "R_m", '"600 mohm"', "R_m", 0.6),
    ("transmission", "k_a", '"15 kN m/rad"', "k_a", 1.5e4),
    ("controller", "T_s", '"1 ms"', "T_s", 1.0e-3),
    ("transmission", "N_g", "250", "N_g", 250.0),  # a TOML integer
)


@pytest.mark.parametrize(("section", "key", "toml_value", "field", "expected_si"), ACCEPTED_UNITS,
                         ids=[f"{key}={value}" for _, key, value, _, _ in ACCEPTED_UNITS])
def test_unit_strings_are_converted_to_si(section: str, key: str, toml_value: str, field: str,
                                          expected_si: float, tmp_path: Path) -> None:
    hardware_file = write_hardware_file(tmp_path, set_value(REFERENCE_TEXT, section, key, toml_value))
    hardware = load_hardware(hardware_file)
    assert math.isclose(hardware[field], expected_si, rel_tol=1e-15, abs_tol=0.0)
    assert isinstance(hardware[field], float)


REFERENCE_VALUES_WITH_UNITS = (
    ("motor", "R_m", '"600 mohm"'),
    ("motor", "L_m", '"0.3 mH"'),
    ("motor", "J_m", '"800 g cm^2"'),  # 0.8 kg * 1e-4 m^2 = 8e-5 kg m^2
    ("transmission", "k_a", '"15 kN m/rad"'),
    ("plate", "k_p", '"4 kN/mm"'),
    ("plate", "gap", '"2 mm"'),
    ("controller", "T_s", '"1 ms"'),
)


def test_the_reference_values_written_with_units_give_the_same_hardware(tmp_path: Path) -> None:
    text = REFERENCE_TEXT
    for section, key, toml_value in REFERENCE_VALUES_WITH_UNITS:
        text = set_value(text, section, key, toml_value)
    generation = generate_files(write_hardware_file(tmp_path, text))
    assert generation.report.passed
    reference = load_hardware(paths.REFERENCE_HARDWARE)
    assert generation.hardware.values.keys() == reference.values.keys()
    for field, value in reference.values.items():
        assert math.isclose(generation.hardware[field], value, rel_tol=1e-15), field


# --- the real CLI leaves the output folder exactly as it was ----------------------------------------------------

def run_seca(*arguments: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([SECA, *map(str, arguments)], capture_output=True, text=True, timeout=CLI_TIMEOUT_S,
                          check=False)


FolderState = dict[str, tuple[str, int, int, bytes]]


def folder_state(root: Path) -> FolderState:
    """Every entry under ``root`` (and ``root`` itself): kind, inode, mode and, for files, mtime and bytes."""
    state: FolderState = {}
    for path in [root, *sorted(root.rglob("*"))]:
        relative = path.relative_to(root).as_posix()
        info = path.lstat()
        if path.is_dir():
            state[relative] = ("dir", info.st_ino, info.st_mode, b"")
        else:
            state[relative] = (f"file@{info.st_mtime_ns}", info.st_ino, info.st_mode, path.read_bytes())
    return state


def hidden_staging_siblings(out_dir: Path) -> list[str]:
    pattern = re.compile(rf"^\.{re.escape(out_dir.name)}\.(new|old)-")
    return sorted(name for name in os.listdir(out_dir.parent) if pattern.match(name))


@pytest.fixture(scope="module")
def generated_reference_output(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One successful `seca generate` of the reference file, copied by each test."""
    out = tmp_path_factory.mktemp("reference-output") / OUTPUT_NAME
    result = run_seca("generate", "--out", out)
    assert result.returncode == 0, result.stderr
    assert (out / "manifest.json").is_file()
    return out


@pytest.fixture
def previous_output(generated_reference_output: Path, tmp_path: Path) -> Path:
    """A private copy of a seca output folder, alone in its parent folder."""
    out = tmp_path / "work" / OUTPUT_NAME
    shutil.copytree(generated_reference_output, out)
    return out


def assert_refused_and_untouched(result: subprocess.CompletedProcess[str], out: Path, before: FolderState | None,
                                 expected_in_first_line: str) -> None:
    assert result.returncode == 2, result.stderr
    first_line = result.stderr.splitlines()[0]
    assert first_line.startswith("seca generate: error: ")
    assert expected_in_first_line in first_line
    if before is None:
        assert not out.exists()
    else:
        assert folder_state(out) == before
    assert hidden_staging_siblings(out) == []
    assert sorted(os.listdir(out.parent)) == ([] if before is None else [out.name])


@pytest.mark.parametrize("refusal", REFUSALS, ids=REFUSAL_IDS)
def test_cli_refusal_leaves_output_folder_byte_for_byte(refusal: Refusal, previous_output: Path,
                                                         tmp_path: Path) -> None:
    bad = write_hardware_file(tmp_path / "input", refusal.text)
    before = folder_state(previous_output)
    flags = ("--allow-implausible",) if refusal.allow_implausible else ()
    result = run_seca("generate", *flags, "--hardware", bad, "--out", previous_output)
    assert_refused_and_untouched(result, previous_output, before, f"error: {refusal.expected_key(bad.name)}: ")
    assert result.stdout == ""


def test_the_folder_snapshot_sees_a_regeneration(previous_output: Path, tmp_path: Path) -> None:
    """Control: a successful run with other (valid) hardware does change the snapshot the refusals compare."""
    other = write_hardware_file(tmp_path / "input", set_value(REFERENCE_TEXT, "drive", "V_max", "24.0"))
    before = folder_state(previous_output)
    result = run_seca("generate", "--hardware", other, "--out", previous_output)
    assert result.returncode == 0, result.stderr
    after = folder_state(previous_output)
    assert after != before
    assert after.keys() == before.keys()
    assert hidden_staging_siblings(previous_output) == []


def test_cli_refusal_does_not_create_a_missing_output_folder(tmp_path: Path) -> None:
    bad = write_hardware_file(tmp_path / "input", REFUSALS[0].text)
    out = tmp_path / "work" / OUTPUT_NAME
    out.parent.mkdir()
    result = run_seca("generate", "--hardware", bad, "--out", out)
    assert_refused_and_untouched(result, out, None, "clutch.mu_max")


def test_cli_refuses_a_missing_hardware_file_naming_the_path(previous_output: Path, tmp_path: Path) -> None:
    missing = tmp_path / "input" / "no_such_hardware.toml"
    before = folder_state(previous_output)
    result = run_seca("generate", "--hardware", missing, "--out", previous_output)
    assert_refused_and_untouched(result, previous_output, before, str(missing))
    assert "not found" in result.stderr.splitlines()[0]


def test_cli_refuses_a_foreign_non_empty_folder_and_leaves_it_alone(tmp_path: Path) -> None:
    foreign = tmp_path / "work" / "my_project"
    (foreign / "src").mkdir(parents=True)
    (foreign / "notes.txt").write_bytes(b"not generated by seca\n")
    (foreign / "src" / "main.c").write_bytes(b"int main(void) { return 0; }\n")
    before = folder_state(foreign)
    result = run_seca("generate", "--out", foreign)  # the reference hardware: only the folder is wrong
    assert_refused_and_untouched(result, foreign, before, str(foreign))
    assert "manifest.json" in result.stderr.splitlines()[0]


def test_cli_accepts_an_empty_existing_folder(tmp_path: Path) -> None:
    out = tmp_path / "work" / OUTPUT_NAME
    out.mkdir(parents=True)
    result = run_seca("generate", "--out", out)
    assert result.returncode == 0, result.stderr
    assert (out / "manifest.json").is_file()
    assert hidden_staging_siblings(out) == []
