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
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from hardware_text import REFERENCE, REFERENCE_TEXT, add_line, key_line_index, remove_key, set_value
from seca.audit.rules import validate
from seca.codegen.context import derived_constant_values, parameter_values
from seca.derivation.defaults import load_hardware, parse_hardware
from seca.errors import HardwareError
from seca.files import paths
from seca.files.output import write_folder
from seca.hardware.fields import implausible_allowed
from seca.pipeline.generate import generate_files
from seca_command import seca_executable

CLI_TIMEOUT_S = 120
BAD_FILE_NAME = "bad_hardware.toml"
OUTPUT_NAME = "generated"


SECA = seca_executable()


# --- editing the reference text ---------------------------------------------------------------------------------


def rename_key(text: str, section: str, old_key: str, new_key: str) -> str:
    """Rename a key of ``[section]``, keeping its value and comment."""
    lines = text.splitlines(keepends=True)
    index = key_line_index(lines, section, old_key)
    lines[index] = re.sub(rf"^(\s*){re.escape(old_key)}", rf"\g<1>{new_key}", lines[index], count=1)
    return "".join(lines)


def replace_once(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def line_number_of(text: str, section: str, key: str) -> int:
    """1-based line number of ``key`` in ``[section]``."""
    return key_line_index(text.splitlines(keepends=True), section, key) + 1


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
    Refusal("gear efficiency above 1", set_value(REFERENCE_TEXT, "transmission", "efficiency_forward", "1.2"),
            "transmission.efficiency_forward", "plausible range", ("1.2",)),
    Refusal("gear efficiency above 1, implausible allowed",
            set_value(REFERENCE_TEXT, "transmission", "efficiency_back", "1.05"), "transmission.efficiency_back",
            "efficiency_back <= 1", ("create energy",), allow_implausible=True),
    Refusal("zero gear efficiency", set_value(REFERENCE_TEXT, "transmission", "efficiency_back", "0"),
            "transmission.efficiency_back", "positive", ("> 0",)),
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


def test_the_gear_efficiencies_are_optional_at_the_ideal_gear() -> None:
    """A file without them (as before they existed) takes 1 for both: the paper's ideal gear (1b), where the band
    at rest has no load-dependent part (hold_band_fraction = (1 / 1 - 1) / 1 = 0)."""
    text = remove_key(remove_key(REFERENCE_TEXT, "transmission", "efficiency_forward"), "transmission",
                      "efficiency_back")
    hardware = parse_hardware(text, "old_style.toml")
    assert (hardware["eta_forward"], hardware["eta_back"]) == (1.0, 1.0)
    assert derived_constant_values(hardware)["hold_band_fraction"] == 0.0
    reference = derived_constant_values(load_hardware(paths.REFERENCE_HARDWARE))
    assert float(reference["hold_band_fraction"]) == pytest.approx((1 / 0.9 - 0.8) / 0.8, rel=1e-15)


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
@pytest.mark.slow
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


# --- hardware values at the trust boundary (issue 10): each reproducer of the fuzzer's findings ------------------

def refusal_of(text: str, allow_implausible: bool = False, precision: str = "double") -> HardwareError | None:
    """What `seca validate` decides: the first refusal of parse + validate, or None when the file is accepted."""
    try:
        with implausible_allowed(allow_implausible):
            validate(parse_hardware(text, "hw.toml"), precision).raise_for_failures()
    except HardwareError as error:
        return error
    return None


def edited(*edits: tuple[str, str, str]) -> str:
    text = REFERENCE_TEXT
    for section, key, toml_value in edits:
        text = set_value(text, section, key, toml_value)
    return text


QUICK_REFUSALS = (  # (edits, expected key, expected rule, a fragment of the message)
    ((("motor", "R_m", '"10**400 ohm"'),), "motor.R_m", "quantity syntax", "10**400"),
    ((("controller", "T_s", '"9**9**9 s"'),), "controller.T_s", "quantity syntax", "exponent"),
    ((("motor", "R_m", '"2**2**2**2**2**2 ohm"'),), "motor.R_m", "quantity syntax", "exponent"),
    ((("motor", "R_m", '"1 ohm**99"'),), "motor.R_m", "quantity syntax", "unexpected"),
    ((("motor", "R_m", '"1,5 ohm"'),), "motor.R_m", "decimal point", "use a decimal point"),
    ((("plate", "gap", '"2,5 mm"'),), "plate.gap", "decimal point", "use a decimal point"),
    ((("plate", "r_p", '"' + "8" * 50_000 + ' mm"'),), "plate.r_p", "length", "50003 characters"),
    ((("drive", "V_max", "[" * 1000 + "]" * 1000),), "hw.toml", "TOML syntax", "nested too deeply"),
)


@pytest.mark.parametrize(("edits", "key", "rule", "fragment"), QUICK_REFUSALS,
                         ids=["power-400", "exponent-tower", "long-tower", "big-unit-power", "decimal-comma-ohm",
                              "decimal-comma-mm", "50k-characters", "1000-deep-array"])
def test_hostile_value_strings_are_refused_quickly_without_echoing_them(edits: tuple, key: str, rule: str,
                                                                      fragment: str) -> None:
    text = edited(*edits)
    refusal_of(REFERENCE_TEXT)  # warm up: the unit registry and the gain key names are built once per process
    start = time.perf_counter()
    error = refusal_of(text)
    elapsed = time.perf_counter() - start
    assert error is not None and (error.key, error.rule) == (key, rule)
    assert fragment in str(error)
    assert elapsed < 0.05, f"{elapsed:.3f} s"  # before any derivation: the grammar refuses in microseconds
    assert len(str(error)) < 400 and "\n" not in str(error)
    assert "8" * 61 not in str(error)  # at most 60 characters of the input are echoed


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "huge.toml"
    path.write_text(REFERENCE_TEXT + "#" * 70_000 + "\n", encoding="utf-8")
    with pytest.raises(HardwareError) as caught:
        load_hardware(path)
    assert caught.value.rule == "size" and "65536 bytes" in str(caught.value)
    assert load_hardware(paths.REFERENCE_HARDWARE).values  # control: the 2 KiB reference is read


IMPLAUSIBLE = (  # (edits, key named by the plausibility rule) — each is accepted physics-wise but not plausible
    ((("motor", "R_m", "1e308"),), "motor.R_m"),
    ((("plate", "k_p", "1e308"),), "plate.k_p"),
    ((("transmission", "N_g", "1e308"),), "transmission.N_g"),
    ((("transmission", "N_g", "1e9"),), "transmission.N_g"),
    ((("drive", "V_max", "1e308"),), "drive.V_max"),
    ((("drive", "V_max", '"1 MV"'),), "drive.V_max"),
    ((("plate", "gap", "0.0"),), "plate.gap"),
    ((("plate", "gap", "1e-300"),), "plate.gap"),
    ((("plate", "gap", '"1 km"'),), "plate.gap"),
    ((("motor", "T_static", "1e308"),), "motor.T_static"),
    ((("clutch", "R_c", "1e-308"),), "clutch.R_c"),
    ((("drive", "encoder_resolution", "10.0"),), "drive.encoder_resolution"),
    ((("controller", "T_s", '"1 ns"'),), "controller.T_s"),
    ((("motor", "k_t", "0.0005"),), "motor.k_t"),
    ((("clutch", "mu_max", repr(0.2 + 2e-16)), ("clutch", "mu_0", repr(0.2 + 1e-16))), "clutch.mu_max"),
    (tuple((section, key, "0.0") for section, key in (("motor", "T_coulomb"), ("motor", "T_static"),
                                                      ("motor", "b_viscous"), ("plate", "T_coulomb"),
                                                      ("plate", "b_viscous"))), "motor.T_coulomb"),
)
IMPLAUSIBLE_IDS = ["R_m-1e308", "k_p-1e308", "N_g-1e308", "N_g-1e9", "V_max-1e308", "V_max-1MV", "gap-0",
                   "gap-1e-300", "gap-1km", "T_static-1e308", "R_c-1e-308", "10-rad-per-count", "T_s-1ns",
                   "k_t-k_m-over-100", "mu-range-2e-16", "no-friction"]


@pytest.mark.parametrize(("edits", "key"), IMPLAUSIBLE, ids=IMPLAUSIBLE_IDS)
def test_implausible_values_are_refused_naming_the_key(edits: tuple, key: str) -> None:
    error = refusal_of(edited(*edits))
    assert error is not None and error.key == key, error
    assert "--allow-implausible" in str(error) or error.rule.startswith(("|k_t", "mu_max - mu_min", "at least"))


@pytest.mark.parametrize(("edits", "key"), IMPLAUSIBLE, ids=IMPLAUSIBLE_IDS)
def test_implausible_values_allowed_are_still_refused_or_finite(edits: tuple, key: str) -> None:
    """With --allow-implausible no exception but HardwareError, and an accepted file has finite constants."""
    for precision in ("double", "float"):
        text = edited(*edits)
        error = refusal_of(text, allow_implausible=True, precision=precision)
        if error is None:
            with implausible_allowed(True):
                hardware = parse_hardware(text)
            derived = derived_constant_values(hardware)
            assert all(math.isfinite(float(value)) for value in derived.values())
        else:
            assert "\n" not in str(error) and error.rule != "plausible range"


EXTREMES_ALLOWED = (  # (edits, precision, key, rule) of the reproducers under --allow-implausible
    ((("clutch", "R_c", "1e-308"),), "float", "clutch.R_c", "every parameter finite"),
    ((("plate", "k_p", "1e308"),), "double", "plate.k_p", "every parameter finite"),
    ((("drive", "V_max", "1e308"),), "double", "drive.V_max", "every parameter finite"),
    ((("clutch", "R_c", "1e-40"),), "float", "clutch.R_c", "every parameter finite"),
    ((("plate", "gap", "0.0"),), "double", "controller.epsilon", "finite default"),
    ((("plate", "gap", "1e-300"),), "double", "controller.epsilon", "finite default"),
    ((("motor", "T_static", "1e308"),), "double", "controller.sigma", "finite default"),
    ((("transmission", "N_g", "1e308"),), "double", "controller.epsilon", "finite default"),
    ((("motor", "T_coulomb", "1.0"),), "double", "motor.T_static", "T_static >= T_coulomb"),
)


@pytest.mark.parametrize(("edits", "precision", "key", "rule"), EXTREMES_ALLOWED,
                         ids=["R_c-1e-308-float", "k_p-1e308", "V_max-1e308", "R_c-1e-40-float", "gap-0",
                              "gap-1e-300", "T_static-1e308", "N_g-1e308", "T_coulomb-above-static"])
def test_extremes_allowed_are_refused_by_the_rule_that_protects_the_code(edits: tuple, precision: str, key: str,
                                                                        rule: str) -> None:
    error = refusal_of(edited(*edits), allow_implausible=True, precision=precision)
    assert error is not None and error.key == key and error.rule.startswith(rule), error
    if rule == "finite default":  # names the cause: a zero input, or the value furthest from the reference
        (edit,) = edits
        assert f"{edit[0]}.{edit[1]}" in str(error)


def test_a_tiny_given_lambda_is_refused_naming_it() -> None:
    text = add_line(REFERENCE_TEXT, "controller", "lambda = 5e-324")
    error = refusal_of(text, allow_implausible=True)
    assert error is not None and error.key == "controller.K" and error.rule == "finite default"
    assert "controller.lambda = 4.94066e-324" in str(error)


def test_a_tiny_radius_is_representable_in_double_but_not_in_float() -> None:
    """The representability rule depends on the precision: 1e-40 m is a normal double, below float32's range."""
    assert refusal_of(REFERENCE_TEXT, precision="float") is None
    tiny = edited(("clutch", "R_c", "1e-40"))
    assert refusal_of(tiny, allow_implausible=True, precision="double") is None
    error = refusal_of(tiny, allow_implausible=True, precision="float")
    assert error is not None and error.key == "clutch.R_c" and error.rule.startswith("every parameter finite")


def test_validate_and_generate_refuse_with_the_same_key_and_rule(tmp_path: Path) -> None:
    """One rule set: for files refused for different reasons, generate_files names what validate names."""
    texts = [REFUSALS[0].text, edited(("drive", "V_max", "1e308")), edited(("plate", "k_p", "1e308")),
             edited(("transmission", "N_g", "1e308")), edited(("plate", "gap", "0.0"))]
    for allow in (False, True):
        for text in texts:
            expected = refusal_of(text, allow_implausible=allow)
            assert expected is not None
            with pytest.raises(HardwareError) as caught, implausible_allowed(allow):
                generate_files(write_hardware_file(tmp_path, text))
            assert (caught.value.key, caught.value.rule) == (expected.key, expected.rule)


# --- accepted files at the edges of the plausible ranges compile warning-free (double and float) ---------------

EDGE_FILES = {
    "stiff": ((("plate", "k_p", "1e9"), ("transmission", "k_a", "1e7"), ("transmission", "N_g", "1e4")), False),
    "fast": ((("controller", "T_s", "1e-5"), ("drive", "encoder_resolution", "1e-6"), ("motor", "L_m", "1e-6"),
              ("plate", "J_a", "1e-5")), False),
    "large": ((("plate", "r_p", "0.5"), ("plate", "gap", "0.02"), ("drive", "V_max", "100.0"),
               ("motor", "R_m", "100.0"), ("plate", "b_viscous", "10.0"), ("plate", "T_coulomb", "100.0")), False),
    "small": ((("motor", "T_coulomb", "0.0"), ("plate", "T_coulomb", "0.0"), ("plate", "b_viscous", "0.0"),
               ("clutch", "R_c", "0.01"), ("clutch", "mu_min", "0.01"), ("plate", "gap", "1e-4"),
               ("transmission", "N_g", "1.0")), False),
    "heavy rotor, allowed": ((("motor", "J_m", "1e30"),), True),
    "tiny clutch, allowed": ((("clutch", "R_c", "1e-30"),), True),
}


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", list(EDGE_FILES), ids=[n.replace(" ", "-").replace(",", "") for n in EDGE_FILES])
def test_edge_files_generate_finite_constants_and_compile_with_strict_flags(name: str, precision: str,
                                                                             tmp_path: Path) -> None:
    from conftest import require_tool
    from support import compile_shared

    require_tool("gcc")
    edits, allow = EDGE_FILES[name]
    path = write_hardware_file(tmp_path, edited(*edits))
    with implausible_allowed(allow):
        generation = generate_files(path, precision, unaudited=True)
    assert generation.report.passed
    assert bool(generation.report.warnings) == allow
    values = parameter_values(generation.hardware)
    assert all(math.isfinite(value) for value in values.values())
    write_folder(tmp_path / "out", generation.files)
    compile_shared(tmp_path / "out" / "c")


# --- the command line: one line, exit 2, the same decision in validate, generate and audit; units printed -------

def test_cli_validate_prints_each_value_in_the_unit_of_its_rule() -> None:
    result = run_seca("validate")
    assert result.returncode == 0, result.stderr
    lines = {line.split()[1]: line for line in result.stdout.splitlines()[1:] if line.startswith("  ok")}
    assert "0 < alpha < 90 deg  (value 20 deg)" in result.stdout  # alpha in the rule's degrees, not 0.349 rad
    assert "0.1 mm <= gap <= 20 mm  (value 2 mm)" in lines["plate.gap"]
    assert "tau_q / T_s >= 5  (value 16 samples)" in result.stdout
    assert re.search(r"representable in double .*decades", result.stdout)


def test_cli_allow_implausible_turns_a_range_into_a_warning(tmp_path: Path) -> None:
    path = write_hardware_file(tmp_path, edited(("drive", "V_max", '"150 V"')))
    refused = run_seca("validate", "--hardware", path)
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert refused.stderr.startswith("seca validate: error: drive.V_max: 150 V is outside [1, 100] V")
    allowed = run_seca("validate", "--allow-implausible", "--hardware", path)
    assert allowed.returncode == 0, allowed.stderr
    assert re.search(r"warn drive\.V_max +1 V <= V_max <= 100 V +\(value 150 V\)", allowed.stdout)
    assert "seca: warning: drive.V_max:" in allowed.stderr


@pytest.mark.parametrize("command", ["validate", "audit", "generate"])
def test_cli_commands_refuse_a_hostile_file_in_one_line(command: str, tmp_path: Path) -> None:
    """A key with a newline, a 50 kB value: one escaped line of stderr, exit 2, for every command alike."""
    text = add_line(REFERENCE_TEXT, "motor", '"R_m\\nFAKE: injected" = 1.0')
    path = write_hardware_file(tmp_path, text)
    extra = ("--out", tmp_path / "out") if command == "generate" else ()
    result = run_seca(command, "--hardware", path, *extra)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert result.stderr.startswith(f"seca {command}: error: motor.'R_m\\nFAKE: injected': unknown key")
    long_value = write_hardware_file(tmp_path / "long", edited(("plate", "r_p", '"' + "8" * 50_000 + ' mm"')))
    result = run_seca(command, "--hardware", long_value, *extra)
    assert result.returncode == 2 and len(result.stderr) < 400 and "plate.r_p" in result.stderr
    assert not (tmp_path / "out").exists()


def test_cli_audit_validates_first(tmp_path: Path) -> None:
    """`seca audit` refuses an implausible file before any obligation, with validate's key and rule."""
    path = write_hardware_file(tmp_path, edited(("transmission", "N_g", "1e9")))
    result = run_seca("audit", "--hardware", path)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.startswith("seca audit: error: transmission.N_g: ")
    assert "(rule: plausible range)" in result.stderr


def test_a_given_gain_far_from_its_default_is_implausible() -> None:
    """K = 5000 N m s/rad is 5.5 decades above K = 4 lambda J_bar = 0.016 of the reference; 0.05 N m is fine."""
    far = add_line(REFERENCE_TEXT, "controller", 'K = "5000 N m s/rad"')
    error = refusal_of(far)
    assert error is not None and error.key == "controller.K" and "5.49 decades" in str(error)
    allowed = refusal_of(far, allow_implausible=True)  # past the warning, the sampled z-loop rule refuses it
    assert allowed is not None and (allowed.key, allowed.rule) == ("controller.K", "K T_s / J_bar <= 0.4")
    assert refusal_of(add_line(REFERENCE_TEXT, "controller", "M = 0.05")) is None
    assert refusal_of(add_line(REFERENCE_TEXT, "controller", "epsilon_dob = 0")) is None  # 0 switches the term off


def test_no_free_stroke_generates_when_the_stroke_scaled_gains_are_given(tmp_path: Path) -> None:
    """gap = 0 (implausible: no clearance) has no default for the four gains scaled by the free stroke; with
    them given and --allow-implausible it generates C that compiles."""
    from conftest import require_tool
    from support import compile_shared

    require_tool("gcc")
    text = edited(("plate", "gap", "0.0"))
    assert refusal_of(text, allow_implausible=True).rule == "finite default"
    for line in ("epsilon = 1e-3", "delta_2 = 1e-5", "epsilon_dob = 0", "delta_2_dob = 0"):
        text = add_line(text, "controller", line)
    with implausible_allowed(True):
        generation = generate_files(write_hardware_file(tmp_path, text), "double", unaudited=True)
    assert [check.key for check in generation.report.warnings] == ["plate.gap"]
    write_folder(tmp_path / "out", generation.files)
    compile_shared(tmp_path / "out" / "c")
