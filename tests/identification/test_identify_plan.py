"""`seca identify plan` (issue 16, item 1): the plan folder, its C, its determinism and its design rules.

Independent checks: the C arrays are read twice, from the source text by a regular expression and by running the
compiled C (double and float), and compared with the CSV read by Python's csv module; the C abort check is run
against the rig's Python one on a grid of inputs; the draft's reduced-model constants are compared with the
generated NumPy module of the reference hardware (the derivation's route, committed in generated/).
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import require_tool
from seca.derivation.defaults import load_hardware
from seca.errors import IdentificationError
from seca.identification.design import (
    FREE_HALF_WINDOW,
    TOLERANCE,
    VOLTAGE_GRID,
    DraftModel,
    design_plan,
    excursion_budget,
    plan_from_hardware,
)
from seca.identification.plan_file import plan_files, read_plan, write_plan
from seca.identification.rig import force_scale, limits_ok

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "examples" / "hardware" / "seca_reference.toml"
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-Wconversion", "-Wshadow",
          "-Wstrict-prototypes", "-Wmissing-prototypes")


def seca(*arguments: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    executable = Path(sys.executable).with_name("seca")
    return subprocess.run([str(executable) if executable.exists() else "seca", *arguments], capture_output=True,
                          text=True, check=False, cwd=cwd)


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The reference plan folder written by the command line, and what the command printed."""
    folder = tmp_path_factory.mktemp("plan") / "plan"
    result = seca("identify", "plan", "--hardware", str(REFERENCE), "--out", str(folder))
    assert result.returncode == 0, result.stderr
    return folder, result.stdout


@pytest.fixture(scope="module")
def plan_folder(planned: tuple[Path, str]) -> Path:
    return planned[0]


def test_the_command_prints_purpose_informs_and_limits(planned: tuple[Path, str]) -> None:
    folder, stdout = planned
    for entry in plan_document(folder)["experiments"]:
        assert entry["purpose"] in stdout and ", ".join(entry["informs"]) in stdout
        assert f"counts in [{entry['limits']['counts_min']}, {entry['limits']['counts_max']}]" in stdout
    assert "note: From voltage and encoder position alone" in stdout


def plan_document(folder: Path) -> dict:
    return json.loads((folder / "plan.json").read_text())


def csv_voltages(path: Path) -> tuple[list[float], list[float]]:
    with open(path, newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["time_s", "voltage_v"]
    return [float(r[0]) for r in rows[1:]], [float(r[1]) for r in rows[1:]]


def test_plan_is_byte_identical_across_runs(plan_folder: Path, tmp_path: Path) -> None:
    result = seca("identify", "plan", "--hardware", str(REFERENCE), "--out", str(tmp_path / "again"))
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in plan_folder.iterdir())
    assert names == sorted(p.name for p in (tmp_path / "again").iterdir())
    for name in names:
        assert (tmp_path / "again" / name).read_bytes() == (plan_folder / name).read_bytes(), name


def test_a_different_draft_gives_a_different_plan(plan_folder: Path, tmp_path: Path) -> None:
    """The determinism check can fail: another draft changes the bytes (and the recorded sha256)."""
    other = tmp_path / "other.toml"
    other.write_text(REFERENCE.read_text().replace("k_m = 0.05 ", "k_m = 0.051").replace("k_t = 0.05 ", "k_t = 0.051"))
    files = plan_files(plan_from_hardware(other))
    assert files["steps_low.csv"] != (plan_folder / "steps_low.csv").read_bytes()
    assert json.loads(files["plan.json"])["hardware"]["sha256"] != plan_document(plan_folder)["hardware"]["sha256"]


def test_plan_json_describes_every_experiment(plan_folder: Path) -> None:
    document = read_plan(plan_folder)
    hardware = load_hardware(REFERENCE)
    assert document["hardware"] == {"name": "seca_reference.toml", "sha256": hardware.source_sha256}
    assert document["sample_time_s"] == hardware["T_s"]
    assert document["encoder_resolution_rad"] == hardware["encoder_resolution"]
    kinds = {e["kind"] for e in document["experiments"]}
    assert kinds == {"voltage_pulses", "chirp", "voltage_ramps", "force_ramp"}
    for entry in document["experiments"]:
        time, voltage = csv_voltages(plan_folder / entry["file"])
        assert len(voltage) == entry["samples"]
        assert entry["duration_s"] == pytest.approx(entry["samples"] * document["sample_time_s"])
        assert np.allclose(np.diff(time), document["sample_time_s"], rtol=1e-6)
        assert max(abs(v) for v in voltage) <= entry["limits"]["voltage_v"] <= hardware["V_max"]
        assert entry["purpose"] and entry["informs"] and entry["identifies"]
        assert all(re.fullmatch(r"(motor|plate|transmission)\.\w+", key) for key in entry["informs"])
        assert entry["conditions"]["start_counts_from_open_stop"] > 0 and entry["conditions"]["at_rest"]
        assert voltage[0] == 0.0 and voltage[-1] == 0.0  # at rest at both ends
    force = next(e for e in document["experiments"] if e["kind"] == "force_ramp")
    assert force["conditions"]["mu"] == 0.0 and force["limits"]["force_n"] > 0
    assert any("up to its input gain p" in line for line in document["identifiability"])


def test_voltages_lie_on_the_grid_float_and_double_hold(plan_folder: Path) -> None:
    for entry in plan_document(plan_folder)["experiments"]:
        _, voltage = csv_voltages(plan_folder / entry["file"])
        values = np.array(voltage)
        assert np.array_equal(np.round(values / VOLTAGE_GRID) * VOLTAGE_GRID, values)
        assert np.array_equal(values.astype(np.float32).astype(float), values)


def test_free_space_experiments_keep_the_excursion_rule(plan_folder: Path) -> None:
    """Read from the CSV: the partial sums of volt-seconds over k_m 30 % below the draft's stay within the
    excursion budget (the friction-free bound theta <= |integral u dt| / k_m), and the windows leave the free
    stroke short of a kiss point 30 % nearer."""
    hardware = load_hardware(REFERENCE)
    model = DraftModel.from_values(hardware.values)
    for entry in plan_document(plan_folder)["experiments"]:
        if entry["kind"] not in ("voltage_pulses", "chirp"):
            continue
        _, voltage = csv_voltages(plan_folder / entry["file"])
        swing = np.cumsum(voltage) * hardware["T_s"] / ((1 - TOLERANCE) * hardware["k_m"])
        assert np.max(np.abs(swing)) <= 1.02 * excursion_budget(model), entry["name"]
        top = entry["conditions"]["start_counts_from_open_stop"] + entry["limits"]["counts_max"]
        assert top * hardware["encoder_resolution"] < (1 - TOLERANCE) * model.theta_contact
    assert FREE_HALF_WINDOW < 0.5


def generated_reference_module():
    spec = importlib.util.spec_from_file_location("seca_generated_reference", REPO / "generated" / "numpy" /
                                                  "seca_controller.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_draft_constants_equal_the_generated_module() -> None:
    """The plan's reduced model (8), (16b), (19a)-(19d) against the derivation's generated NumPy module."""
    module = generated_reference_module()
    params = module.DEFAULT_PARAMS
    values = load_hardware(REFERENCE).values
    model = DraftModel.from_values(values)
    assert model.J_bar == pytest.approx(params.J_m_bar, rel=1e-12)
    assert model.p == pytest.approx(params.p_gain, rel=1e-12)
    assert model.theta_contact == pytest.approx(params.theta_m_contact, rel=1e-12)
    assert model.beta == pytest.approx(params.beta, rel=1e-12)
    assert model.phi_coulomb == pytest.approx(params.phi1_0, rel=1e-12)
    at_zero = dataclasses.replace(params, R_c=0.0, r_min=0.0, r_max=np.inf)  # xi(mu) = beta, as at mu = 0
    assert model.r0 == pytest.approx(float(module.reaction_stiffness(params.mu_min, at_zero)), rel=1e-12)
    assert model.Phi0 == pytest.approx(float(module.normal_force_gain(params.mu_min, at_zero)), rel=1e-12)
    limit = float(module.normal_force_gain(params.mu_min)) * (params.p_gain * params.V_max - params.phi1_0) / float(
        module.reaction_stiffness(params.mu_min))
    assert force_scale(values) == pytest.approx(limit, rel=1e-12)


def c_arrays_from_source(source: str) -> dict[str, list[float]]:
    arrays = {}
    for name, body in re.findall(r"static const seca_exp_real_t voltage_(\w+)\[\w+\] = \{(.*?)\};", source, re.S):
        arrays[name] = [float(v) for v in re.findall(r"SECA_EXP_C\(([^)]*)\)", body)]
    return arrays


def test_csv_equals_the_c_array_source(plan_folder: Path) -> None:
    arrays = c_arrays_from_source((plan_folder / "seca_experiments.c").read_text())
    document = plan_document(plan_folder)
    assert sorted(arrays) == sorted(e["name"] for e in document["experiments"])
    for entry in document["experiments"]:
        assert arrays[entry["name"]] == csv_voltages(plan_folder / entry["file"])[1]


DRIVER = r"""
#include <stdio.h>
#include "seca_experiments.h"
int main(void) {
    unsigned int e, k;
    for (e = 0u; e < SECA_EXP_COUNT; ++e) {
        printf("experiment %u %lu %ld %ld %.17g %.17g\n", e, (unsigned long)seca_experiments[e].samples,
               (long)seca_experiments[e].counts_min, (long)seca_experiments[e].counts_max,
               (double)seca_experiments[e].voltage_max, (double)seca_experiments[e].force_max);
        for (k = 0u; k < seca_experiments[e].samples; ++k) {
            printf("%.17g\n", (double)seca_experiments[e].voltage[k]);
        }
    }
    return 0;
}
"""


def build_and_run(folder: Path, tmp_path: Path, precision: str, driver: str = DRIVER) -> str:
    gcc = require_tool("gcc")
    (tmp_path / "driver.c").write_text(driver)
    program = tmp_path / f"driver_{precision}"
    flags = [*STRICT, "-O1", *(["-DSECA_EXP_FLOAT"] if precision == "float" else [])]
    command = [gcc, *flags, f"-I{folder}", str(folder / "seca_experiments.c"), str(tmp_path / "driver.c"),
               "-o", str(program)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0 and not result.stderr, f"{' '.join(command)}\n{result.stderr}"
    return subprocess.run([str(program)], capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_compiles_warning_free_and_holds_the_csv(plan_folder: Path, tmp_path: Path, precision: str) -> None:
    output = build_and_run(plan_folder, tmp_path, precision).split("experiment ")[1:]
    document = plan_document(plan_folder)
    assert len(output) == len(document["experiments"])
    for block, entry in zip(output, document["experiments"], strict=True):
        lines = block.strip().splitlines()
        _index, samples, low, high, vmax, fmax = lines[0].split()
        limits = entry["limits"]
        assert (int(samples), int(low), int(high)) == (entry["samples"], limits["counts_min"], limits["counts_max"])
        assert float(vmax) == limits["voltage_v"]
        if limits["force_n"] is None:
            assert float(fmax) == 0.0
        else:
            assert float(fmax) == limits["force_n"]  # a whole number of N: exact in float and double
        assert [float(v) for v in lines[1:]] == csv_voltages(plan_folder / entry["file"])[1]


LIMITS_DRIVER = r"""
#include <stdio.h>
#include <math.h>
#include "seca_experiments.h"
int main(void) {
    unsigned int e;
    int c, v, f, m;
    const double volts[] = {0.0, 0.5, 0.999, 1.0, 1.001, 3.0, -3.0, NAN};
    const double forces[] = {0.0, 100.0, 1e4, 1e9, NAN};
    for (e = 0u; e < SECA_EXP_COUNT; ++e) {
        const seca_exp_t *x = &seca_experiments[e];
        const long counts[] = {0L, (long)x->counts_min, (long)x->counts_min - 1L, (long)x->counts_max,
                               (long)x->counts_max + 1L};
        for (c = 0; c < 5; ++c) for (v = 0; v < 8; ++v) for (f = 0; f < 5; ++f) for (m = 0; m < 2; ++m) {
            double u = volts[v] * (double)x->voltage_max;
            printf("%u %d %d %d %d %d\n", e, c, v, f, m,
                   seca_exp_limits_ok((seca_exp_id_t)e, (int32_t)counts[c], (seca_exp_real_t)u, m,
                                      (seca_exp_real_t)forces[f]));
        }
    }
    printf("unknown %d\n", seca_exp_limits_ok((seca_exp_id_t)SECA_EXP_COUNT, 0, (seca_exp_real_t)0.0, 0,
                                              (seca_exp_real_t)0.0));
    return 0;
}
"""


def test_c_abort_check_agrees_with_the_rig(plan_folder: Path, tmp_path: Path) -> None:
    """seca_exp_limits_ok (C) and the rig's limits_ok (Python) decide alike on every combination of counts at
    and beyond the window, voltages at and beyond the bound, NaN, and forces with and without a sensor."""
    output = build_and_run(plan_folder, tmp_path, "double", LIMITS_DRIVER).strip().splitlines()
    assert output[-1] == "unknown 0"
    experiments = plan_document(plan_folder)["experiments"]
    volts = [0.0, 0.5, 0.999, 1.0, 1.001, 3.0, -3.0, float("nan")]
    forces = [0.0, 100.0, 1e4, 1e9, float("nan")]
    decisions = {0: 0, 1: 0}
    for line in output[:-1]:
        e, c, v, f, m, ok = (int(x) for x in line.split())
        limits = experiments[e]["limits"]
        counts = [0, limits["counts_min"], limits["counts_min"] - 1, limits["counts_max"], limits["counts_max"] + 1][c]
        force = forces[f] if m else None
        expected = limits_ok(limits, counts, volts[v] * limits["voltage_v"], force)
        if force is not None and force != force and limits["force_n"] is not None:
            expected = False  # a NaN force fails the bound in both (limits_ok: nan <= bound is False)
        assert ok == int(expected), (experiments[e]["name"], counts, volts[v], force)
        decisions[ok] += 1
    assert decisions[0] > 100 and decisions[1] > 100  # both outcomes are exercised


def test_plan_folder_rule_refuses_a_foreign_folder(tmp_path: Path) -> None:
    folder = tmp_path / "plan"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    result = seca("identify", "plan", "--hardware", str(REFERENCE), "--out", str(folder))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "notes.txt" in result.stderr
    assert [p.name for p in folder.iterdir()] == ["notes.txt"]
    again = seca("identify", "plan", "--hardware", str(REFERENCE), "--out", str(tmp_path / "own"))
    assert again.returncode == 0
    assert seca("identify", "plan", "--hardware", str(REFERENCE), "--out", str(tmp_path / "own")).returncode == 0


def test_a_bad_draft_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    draft = tmp_path / "draft.toml"
    draft.write_text(REFERENCE.read_text().replace("R_m = 0.6 ", 'R_m = "0,6 ohm"'))
    result = seca("identify", "plan", "--hardware", str(draft), "--out", str(tmp_path / "plan"))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]
    assert "motor.R_m" in result.stderr and "decimal point" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "plan").exists()


def test_rig_refuses_a_plan_that_is_not_one(plan_folder: Path, tmp_path: Path) -> None:
    folder = tmp_path / "plan"
    shutil.copytree(plan_folder, folder)
    (folder / "steps_low.csv").write_text("time_s,voltage_v\n0,0\n")
    result = seca("identify", "rig", "--hardware", str(REFERENCE), "--plan", str(folder), "--out",
                  str(tmp_path / "logs"))
    assert result.returncode == 2 and "steps_low.csv" in result.stderr and "samples" in result.stderr
    assert not (tmp_path / "logs").exists()
    with pytest.raises(IdentificationError, match="plan format"):
        (folder / "plan.json").write_text("{}")
        read_plan(folder)


#: names a file may have (no "/"): through the command line, to the terminal, plan.json and the C
HOSTILE_FILE_NAMES = {
    "escape_sequence": "hw\x1b[2J\x1b[31m.toml",
    "newline_define": "hw\n#define SECA_EXP_COUNT 0u\nint pwn;\n.toml",
    "trigraph_star": "x??)*??=\nint pwn;.toml",
    "bidi": "kupplung_\u202e_\u00e4.toml",
    "quotes": "a\"'`$(touch PWNED)`\\.toml",
}
#: names only a caller of design_plan can give (a "/" ends a C comment): rendered and compiled
HOSTILE_NAMES = {**HOSTILE_FILE_NAMES, "c_comment_end": "x */ int pwn; /*.toml",
                 "trigraph_newline": "x??/\nint pwn;\n.toml"}


def compiles_without_injection(folder: Path, tmp_path: Path) -> None:
    for c_file in ("seca_experiments.h", "seca_experiments.c"):
        assert all(ord(ch) < 128 for ch in (folder / c_file).read_text())
    gcc = require_tool("gcc")
    obj = tmp_path / "e.o"
    compiled = subprocess.run([gcc, *STRICT, "-c", str(folder / "seca_experiments.c"), "-o", str(obj)],
                              capture_output=True, text=True, check=False)
    assert compiled.returncode == 0, compiled.stderr
    symbols = subprocess.run([require_tool("nm"), str(obj)], capture_output=True, text=True, check=True).stdout
    assert "pwn" not in symbols and "seca_experiments" in symbols
    undefined = subprocess.run([require_tool("nm"), "-u", str(obj)], capture_output=True, text=True, check=True)
    assert undefined.stdout.strip() == ""  # no heap, no libc: nothing outside the file is called


@pytest.mark.parametrize("case", list(HOSTILE_FILE_NAMES))
def test_hostile_draft_file_names_reach_c_json_and_terminal_escaped(planned: tuple[Path, str], tmp_path: Path,
                                                                   case: str) -> None:
    name = HOSTILE_FILE_NAMES[case]
    draft = tmp_path / name
    draft.write_bytes(REFERENCE.read_bytes())
    out = tmp_path / "plan"
    result = seca("identify", "plan", "--hardware", str(draft), "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert len(result.stdout.splitlines()) == len(planned[1].splitlines())
    assert "\x1b" not in result.stdout and "\u202e" not in result.stdout
    assert json.loads((out / "plan.json").read_text())["hardware"]["name"] == name
    compiles_without_injection(out, tmp_path)
    assert not (tmp_path / "PWNED").exists()


@pytest.mark.parametrize("case", list(HOSTILE_NAMES))
def test_hostile_names_in_the_c_are_escaped(tmp_path: Path, case: str) -> None:
    hardware = load_hardware(REFERENCE)
    files = plan_files(design_plan(hardware.values, HOSTILE_NAMES[case], hardware.source_sha256))
    folder = tmp_path / "plan"
    folder.mkdir()
    for name, data in files.items():
        (folder / name).write_bytes(data)
    compiles_without_injection(folder, tmp_path)


def test_hostile_name_check_can_fail() -> None:
    """Without the escape helper the comment-ending name would inject a definition (the check above sees it)."""
    from seca.codegen import render

    name = HOSTILE_NAMES["c_comment_end"]
    environment = render.template_environment()
    environment.filters["c_comment"] = lambda text: text
    context = {"experiments": [], "hardware_name": name, "hardware_sha256": "0", "seca_version": "0"}
    assert "int pwn;" in environment.get_template("seca_experiments.c.jinja").render(ctx=context)
    escaped = render.template_environment().get_template("seca_experiments.c.jinja").render(ctx=context)
    assert "int pwn;" not in escaped


def test_write_plan_returns_what_it_wrote(tmp_path: Path) -> None:
    files = write_plan(plan_from_hardware(REFERENCE), tmp_path / "plan")
    assert {name: (tmp_path / "plan" / name).read_bytes() for name in files} == files


def test_a_free_stroke_too_short_for_pulses_is_refused(tmp_path: Path) -> None:
    """A free stroke of 0.1 mm with a 1 ms loop leaves pulses shorter than two samples: refused, not planned."""
    draft = tmp_path / "short.toml"
    text = REFERENCE.read_text().replace("gap = 2.0e-3 ", "gap = 1.0e-4 ")
    draft.write_text(text.replace("T_s = 1.0e-3 ", "T_s = 2.0e-3 ").replace("tau_q = 0.016 ", "tau_q = 0.032 "))
    result = seca("identify", "plan", "--hardware", str(draft), "--out", str(tmp_path / "plan"))
    assert result.returncode == 2, result.stdout
    assert len(result.stderr.strip().splitlines()) == 1 and "pulses of at least two samples" in result.stderr
    assert not (tmp_path / "plan").exists()
