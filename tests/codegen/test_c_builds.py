"""The generated C as firmware engineers build it: strict flags, Cortex-M4F single precision, CMake, make."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import pytest

import support
from conftest import require_tool

CORTEX_M4F = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
#: software double-precision helpers of the ARM EABI, and the double versions of libm functions
DOUBLE_HELPER = re.compile(r"^(__aeabi_[dl]?d\w*|__aeabi_f2d|__aeabi_d2\w+|__(add|sub|mul|div)df3|__extendsfdf2|"
                           r"__truncdfsf2|(sqrt|pow|exp|log|sin|cos|tan|atan2?|fabs|floor|ceil|fmod|hypot))$")


def undefined_symbols(nm: str, objects: list[Path]) -> set[str]:
    output = subprocess.run([nm, "-u", *map(str, objects)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in output.splitlines() if line.strip() and not line.endswith(":")}


def double_helpers(nm: str, objects: list[Path]) -> set[str]:
    return {symbol for symbol in undefined_symbols(nm, objects) if DOUBLE_HELPER.match(symbol)}


def cross_compile(source: Path, output: Path, extra: tuple[str, ...] = ()) -> Path:
    compiler = require_tool("arm-none-eabi-gcc")
    command = [compiler, *CORTEX_M4F, *support.STRICT_FLAGS, "-O2", *extra, "-c", str(source), "-o", str(output)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"
    return output


@pytest.mark.parametrize("hardware", support.VALID_HARDWARE)
def test_float_build_for_cortex_m4f_uses_no_double(generated, hardware: str, tmp_path: Path) -> None:
    folder = generated(hardware, "float") / "c"
    obj = cross_compile(folder / "seca_controller.c", tmp_path / "seca_controller.o", ("-I", str(folder)))
    nm = require_tool("arm-none-eabi-nm")
    assert double_helpers(nm, [obj]) == set(), "the float build calls double-precision helpers"


def test_double_helper_check_can_fail(tmp_path: Path) -> None:
    """The same check flags code that computes in double on the Cortex-M4F (whose FPU is single precision)."""
    source = tmp_path / "double_math.c"
    source.write_text("#include <math.h>\ndouble f(double x, double y) { return sqrt(x * y + 1.0); }\n")
    obj = cross_compile(source, tmp_path / "double_math.o")
    found = double_helpers(require_tool("arm-none-eabi-nm"), [obj])
    assert any(s.startswith("__aeabi_d") for s in found) and "sqrt" in found


def test_cortex_m4f_link_with_newlib(generated, tmp_path: Path) -> None:
    """The float library links into a bare-metal image (newlib, no OS) calling every static function."""
    folder = generated("seca_reference.toml", "float") / "c"
    main = tmp_path / "main.c"
    main.write_text(
        '#include "seca_controller.h"\n'
        "volatile seca_real_t sink;\n"
        "static seca_ctrl_t controller; /* statically allocated: the complete type is in the header */\n"
        "int main(void) {\n"
        "    const seca_params_t *p = &seca_params_default;\n"
        "    sink = seca_xi(p, 0.3F) + seca_normal_force_gain(p, 0.3F) + seca_reaction_stiffness(p, 0.3F)\n"
        "         + seca_plate_angle(p, 0.3F, 1.0F) + seca_mu_from_reaction_stiffness(p, p->r_min)\n"
        "         + seca_mu_hat_rate(p, 0.3F, 1e-3F) + seca_motor_angle_for_force(p, 0.3F, 100.0F);\n"
        "    seca_ctrl_init(&controller, p);\n"
        "    seca_ctrl_set_mode(&controller, SECA_MODE_ENGAGE);\n"
        "    for (int k = 0; k < 10; ++k) {\n"
        "        sink += seca_ctrl_step(&controller, p, 0.01F * (float)k, 1.0F, 0.0F, 0.0F);\n"
        "    }\n"
        "    sink += seca_ctrl_mu_hat(&controller);\n"
        "    return 0;\n"
        "}\n"
    )
    compiler = require_tool("arm-none-eabi-gcc")
    image = tmp_path / "image.elf"
    command = [compiler, *CORTEX_M4F, *support.STRICT_FLAGS, "-O2", "-I", str(folder), str(main),
               str(folder / "seca_controller.c"), "--specs=nosys.specs", "-lm", "-o", str(image)]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    symbols = subprocess.run([require_tool("arm-none-eabi-nm"), str(image)], capture_output=True, text=True,
                             check=True).stdout
    assert not re.search(r"\b__aeabi_d(add|sub|mul|div)\b", symbols)


def test_double_build_is_warning_free_with_extra_flags(generated, tmp_path: Path) -> None:
    folder = generated("seca_reference.toml", "double") / "c"
    command = ["gcc", *support.STRICT_FLAGS, "-O3", "-Wcast-qual", "-Wstrict-prototypes", "-Wmissing-prototypes",
               "-c", str(folder / "seca_controller.c"), "-o", str(tmp_path / "x.o")]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_domain_violations_return_nan(generated, precision: str) -> None:
    folder = generated("seca_reference.toml", precision)
    library = support.CLibrary(support.compile_shared(folder / "c"), precision)
    params = support.load_module(folder / "numpy" / "seca_controller.py").DEFAULT_PARAMS
    nan, inf = math.nan, math.inf
    outside = [
        ("xi", (params.mu_max * 1.01,)), ("xi", (params.mu_min * 0.99,)), ("xi", (nan,)),
        ("normal_force_gain", (inf,)), ("reaction_stiffness", (-0.1,)),
        ("plate_angle", (0.3, nan)), ("plate_angle", (0.3, -inf)),
        ("mu_from_reaction_stiffness", (params.r_max * 1.01,)), ("mu_from_reaction_stiffness", (0.0,)),
        ("mu_hat_rate", (0.3, nan)), ("mu_hat_rate", (0.9, 0.0)),
        ("motor_angle_for_force", (0.3, -1.0)), ("motor_angle_for_force", (0.3, inf)),
    ]
    for name, arguments in outside:
        assert math.isnan(library.call(name, *arguments)), f"seca_{name}{arguments} is not NaN"
    assert math.isfinite(library.call("plate_angle", 0.3, 0.0))


def documented_add_subdirectory(cmake_lists: Path, folder: Path) -> str:
    """The add_subdirectory call the generated CMakeLists.txt's comment tells a user to write, for ``folder``."""
    match = re.search(r"^#\s+(add_subdirectory\(path/to/this/folder[^)]*\))$", cmake_lists.read_text(), re.M)
    assert match, "the CMakeLists.txt comment shows no add_subdirectory call"
    return match.group(1).replace("path/to/this/folder", f'"{folder}"')


def cmake_project(tmp_path: Path, folder: Path, add_subdirectory: str) -> tuple[Path, Path]:
    project = tmp_path / "firmware"
    project.mkdir()
    (project / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(firmware C)\n"
        f"{add_subdirectory}\n"
        "add_executable(app main.c)\ntarget_link_libraries(app PRIVATE seca_controller)\n"
    )
    (project / "main.c").write_text(
        '#include <stdio.h>\n#include "seca_controller.h"\n'
        'int main(void) { int unused; printf("%.17g\\n", seca_xi(&seca_params_default, 0.3)); return 0; }\n'
    )
    return project, tmp_path / "build"


def test_cmake_add_subdirectory_as_documented_builds_and_runs(generated, tmp_path: Path) -> None:
    """The comment's add_subdirectory form works for a folder outside the user's project, and the library's
    -Werror does not reach the user's target (its main.c has an unused variable)."""
    cmake = require_tool("cmake")
    folder = generated("seca_reference.toml", "double") / "c"
    assert not folder.is_relative_to(tmp_path)
    project, build = cmake_project(tmp_path, folder, documented_add_subdirectory(folder / "CMakeLists.txt", folder))
    for command in ([cmake, "-S", str(project), "-B", str(build)], [cmake, "--build", str(build), "--verbose"]):
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        assert result.returncode == 0, result.stdout + result.stderr
    app_compile = [line for line in result.stdout.splitlines() if "main.c" in line and " -c " in line]
    library_compile = [line for line in result.stdout.splitlines() if "seca_controller.c" in line and " -c " in line]
    assert app_compile and "-Werror" not in app_compile[0] and "-Werror" in library_compile[0]
    printed = float(subprocess.run([str(build / "app")], capture_output=True, text=True, check=True).stdout)
    params = support.load_module(folder.parent / "numpy" / "seca_controller.py").DEFAULT_PARAMS
    hand = 2 * params.r_p * math.tan(params.alpha) - 0.3 * params.R_c  # (15b) by hand
    assert printed == pytest.approx(hand, rel=1e-14)


def test_cmake_one_argument_add_subdirectory_fails_outside_the_project(generated, tmp_path: Path) -> None:
    """Why the comment documents two arguments: the one-argument form is refused for an outside folder."""
    cmake = require_tool("cmake")
    folder = generated("seca_reference.toml", "double") / "c"
    project, build = cmake_project(tmp_path, folder, f'add_subdirectory("{folder}")')
    result = subprocess.run([cmake, "-S", str(project), "-B", str(build)], capture_output=True, text=True,
                            check=False)
    assert result.returncode != 0 and "binary directory must be explicitly" in " ".join(result.stderr.split())


MAKEFILE = """include {folder}/seca_controller.mk
CFLAGS := -O2 -Wall -Wextra
CPPFLAGS += $(SECA_CONTROLLER_CPPFLAGS)
app: main.o $(SECA_CONTROLLER_OBJS)
\t$(CC) $(LDFLAGS) $^ $(SECA_CONTROLLER_LDLIBS) -o $@
"""
#: the user's own file: compiles, with a warning (an unused variable), which must not become an error
USER_MAIN = ('#include "seca_controller.h"\n'
             "int main(void) { int unused; return seca_xi(&seca_params_default, 0.3F) > 0.0F ? 0 : 1; }\n")


def run_make(tmp_path: Path, makefile: str, *arguments: str) -> subprocess.CompletedProcess:
    folder_holder = tmp_path / "user"
    folder_holder.mkdir(exist_ok=True)
    (folder_holder / "main.c").write_text(USER_MAIN)
    (folder_holder / "Makefile").write_text(makefile)
    return subprocess.run([require_tool("make"), "-C", str(folder_holder), *arguments], capture_output=True,
                          text=True, check=False)


def test_make_fragment_flags_apply_to_the_library_only(generated, tmp_path: Path) -> None:
    """As the fragment's comment says: the default goal stays the user's `app`, the user's main.c (a warning)
    builds without -Werror, the library object with the user's CFLAGS and its own strict ones, outside the
    generated folder."""
    folder = generated("seca_reference.toml", "float") / "c"
    before = sorted(path.name for path in folder.iterdir())
    result = run_make(tmp_path, MAKEFILE.format(folder=folder))
    assert result.returncode == 0, result.stdout + result.stderr
    commands = result.stdout.splitlines()
    user = next(line for line in commands if "main.c" in line and " -c " in line)
    library = next(line for line in commands if "seca_controller.c" in line)
    assert "-Werror" not in user and "-std=c99" not in user and "-I" in user
    assert "-O2" in library and "-Werror" in library and "-pedantic" in library
    assert "unused" in result.stderr, "the user's warning is reported, not an error"
    assert subprocess.run([str(tmp_path / "user" / "app")], check=False).returncode == 0
    assert (tmp_path / "user" / "build" / "seca_controller" / "seca_controller.o").is_file()
    assert sorted(path.name for path in folder.iterdir()) == before


def test_make_fragment_strict_flags_catch_a_warning_in_the_library(generated, tmp_path: Path) -> None:
    """The library's own -Werror is real (a warning in its source fails its build) and
    SECA_CONTROLLER_WERROR=0 turns it off."""
    original = generated("seca_reference.toml", "float") / "c"
    folder = tmp_path / "c"
    folder.mkdir()
    for name in ("seca_controller.c", "seca_controller.h", "seca_monitors.h", "seca_controller.mk"):
        (folder / name).write_text((original / name).read_text())
    with (folder / "seca_controller.c").open("a") as source:
        source.write("int seca_warns(void);\nint seca_warns(void) { int unused; return 0; }\n")
    failed = run_make(tmp_path, MAKEFILE.format(folder=folder))
    assert failed.returncode != 0 and "unused" in failed.stderr
    passed = run_make(tmp_path, MAKEFILE.format(folder=folder), "SECA_CONTROLLER_WERROR=0")
    assert passed.returncode == 0, passed.stdout + passed.stderr


@pytest.mark.parametrize("precision", ["double", "float"])
def test_no_heap_no_recursion_no_mutable_globals(generated, precision: str, tmp_path: Path) -> None:
    """The object defines only code and read-only data, references no allocator, and no function calls
    itself (gcc's call graph of the translation unit, -fcallgraph-info)."""
    folder = generated("seca_reference.toml", precision) / "c"
    obj = tmp_path / "seca.o"
    command = ["gcc", *support.STRICT_FLAGS, "-O0", "-fcallgraph-info", "-c", str(folder / "seca_controller.c"),
               "-o", str(obj)]
    result = subprocess.run(command, capture_output=True, text=True, check=False, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
    entries = [line.split()[-2:] for line in symbols if len(line.split()) >= 2]
    assert any(kind == "R" and name == "seca_params_default" for kind, name in entries)
    writable = {name for kind, name in entries if kind in "DdBbCGgSs"}
    assert not writable, f"mutable globals: {writable}"
    undefined = undefined_symbols("nm", [obj])
    assert not undefined & {"malloc", "calloc", "realloc", "free", "alloca"}, undefined
    graph = next(tmp_path.glob("*.ci")).read_text()
    edges = re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', graph)
    assert edges, "no call graph edges read: the pattern is wrong"
    calls: dict[str, set[str]] = {}
    for source, target in edges:
        calls.setdefault(source, set()).add(target)

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        for callee in calls.get(start, ()):
            if callee == goal or (callee not in seen and reaches(callee, goal, seen | {callee})):
                return True
        return False

    assert not [f for f in calls if reaches(f, f, {f})], "recursion in the generated C"
