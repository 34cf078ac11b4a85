"""Output folders (issue 10): replaced only when provably seca's own, crash-safe, serialized, one-line failures.

The folders here are built by the tests themselves (their manifest is written with json + hashlib, not with the
generator), so the checks of files/output.py are compared against an independent construction.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from seca.files import output
from seca.files.output import OutputError, foreign_entries, write_file_atomically, write_folder

CLI_TIMEOUT_S = 120
KILLS = 60  # per swap strategy (exchange, two renames): 120 SIGKILLs in all
KILL_BUDGET_S = 12.0  # per strategy
CONCURRENT_WRITERS = 30
PYTHON = sys.executable
SECA = str(Path(sys.executable).with_name("seca")) if Path(sys.executable).with_name("seca").exists() else "seca"


def seca_files(tag: str, count: int = 3, size: int = 64) -> dict[str, bytes]:
    """A folder's files with a seca manifest, built here with json + hashlib (independent of codegen/render)."""
    files = {f"{'c' if i % 2 else 'numpy'}/file_{i:03d}.txt": (f"{tag}:{i}:".encode() * size)[:size]
             for i in range(count)}
    document = {"generator": "seca", "files": {k: hashlib.sha256(v).hexdigest() for k, v in sorted(files.items())}}
    files["manifest.json"] = json.dumps(document, indent=2, sort_keys=True).encode()
    return files


def put(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` plainly (no seca code involved), as a previous run or a user would have."""
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)


def snapshot(root: Path) -> dict[str, tuple[str, bytes]]:
    """Every entry under ``root``: kind and, for files, bytes; a symlink as its target."""
    state: dict[str, tuple[str, bytes]] = {}
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root).as_posix()
        if path.is_symlink():
            state[relative] = ("link", os.readlink(path).encode())
        elif path.is_dir():
            state[relative] = ("dir", b"")
        else:
            state[relative] = ("file", path.read_bytes())
    return state


def files_of(root: Path) -> dict[str, bytes]:
    return {k: v for k, (kind, v) in snapshot(root).items() if kind == "file"}


def hidden_leftovers(out_dir: Path) -> list[str]:
    pattern = re.compile(rf"^\.{re.escape(out_dir.name)}\.(new|old)-")
    return sorted(n for n in os.listdir(out_dir.parent) if pattern.match(n))


def refusal(out_dir: Path, files: dict[str, bytes], force: bool = False) -> str:
    before = snapshot(out_dir) if out_dir.is_dir() else None
    with pytest.raises(OutputError) as caught:
        write_folder(out_dir, files, force=force)
    message = str(caught.value)
    assert "\n" not in message
    if before is not None:
        assert snapshot(out_dir) == before
    assert hidden_leftovers(out_dir) == []
    return message


# --- which folders are seca's ------------------------------------------------------------------------------------

def test_a_previous_output_is_replaced_exactly(tmp_path: Path) -> None:
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    assert files_of(out) == seca_files("A")
    write_folder(out, seca_files("B", count=2))
    assert files_of(out) == seca_files("B", count=2)  # the old third file is gone too
    assert hidden_leftovers(out) == []


def test_an_empty_folder_is_fine(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    write_folder(out, seca_files("A"))
    assert files_of(out) == seca_files("A")


def test_a_folder_with_a_stray_manifest_file_is_not_deleted(tmp_path: Path) -> None:
    out = tmp_path / "project"
    put(out, {"manifest.json": b'{"name": "my web app"}\n', "src/main.c": b"int main(void) { return 0; }\n"})
    message = refusal(out, seca_files("A"))
    assert str(out) in message and "manifest.json" in message


def test_a_seca_looking_manifest_does_not_cover_files_it_does_not_list(tmp_path: Path) -> None:
    out = tmp_path / "project"
    put(out, {"manifest.json": json.dumps({"generator": "seca", "files": {}}).encode(), "thesis.tex": b"\\begin"})
    assert "thesis.tex (unexpected)" in refusal(out, seca_files("A"))


def test_a_folder_whose_manifest_is_a_symlink_is_not_deleted(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    put(elsewhere, seca_files("A"))
    out = tmp_path / "project"
    put(out, {k: v for k, v in seca_files("A").items() if k != "manifest.json"})
    (out / "manifest.json").symlink_to(elsewhere / "manifest.json")
    assert "manifest.json" in refusal(out, seca_files("B"))


def test_a_user_file_inside_a_previous_output_is_named_and_kept(tmp_path: Path) -> None:
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    (out / "c" / "my_notes.txt").write_bytes(b"calibration of unit 7\n")
    assert "c/my_notes.txt (unexpected)" in refusal(out, seca_files("B"))
    write_folder(out, seca_files("B"), force=True)
    assert files_of(out) == seca_files("B")


@pytest.mark.parametrize("change", ["modified", "missing", "symlink", "folder"])
def test_every_kind_of_change_is_named(tmp_path: Path, change: str) -> None:
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    target = out / "numpy" / "file_000.txt"
    if change == "modified":
        target.write_bytes(b"edited by hand")
    elif change == "missing":
        target.unlink()
    elif change == "symlink":
        target.unlink()
        target.symlink_to("/etc/hostname")
    else:
        (out / "build").mkdir()
    expected = "build/ (unexpected)" if change == "folder" else f"numpy/file_000.txt ({change})"
    assert expected in refusal(out, seca_files("B"))


def test_hostile_names_stay_on_one_line(tmp_path: Path) -> None:
    out = tmp_path / "out\nexecute_process(COMMAND touch PWNED)"
    put(out, {"notes\r\n\x1b[2J.txt": b"mine"})
    message = refusal(out, seca_files("A"))
    assert "\\n" in message and "\\x1b" in message and message.isprintable()
    assert "notes" in message and "manifest.json (missing" in message


def test_a_long_list_of_unexpected_files_is_cut_after_a_few(tmp_path: Path) -> None:
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    for i in range(10):
        (out / f"extra_{i}.txt").write_bytes(b"x")
    message = refusal(out, seca_files("B"))
    assert message.count("(unexpected)") == output.SHOWN_NAMES
    assert f"and {10 - output.SHOWN_NAMES} more" in message


def test_the_checker_sees_a_single_flipped_byte(tmp_path: Path) -> None:
    """Control for the crash tests: the completeness check used below does fail on a damaged folder."""
    out = tmp_path / "out"
    write_folder(out, seca_files("A", size=4096))
    assert foreign_entries(out) == []
    data = bytearray((out / "c/file_001.txt").read_bytes())
    data[2000] ^= 1
    (out / "c/file_001.txt").write_bytes(bytes(data))
    assert foreign_entries(out) == ["c/file_001.txt (modified)"]


def test_force_never_replaces_a_symlink_a_file_root_home_or_the_current_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = tmp_path / "real"
    write_folder(real, seca_files("A"))
    (tmp_path / "link").symlink_to(real)
    assert "symlink" in refusal(tmp_path / "link", seca_files("B"), force=True)
    (tmp_path / "file").write_bytes(b"data")
    assert "not a folder" in refusal(tmp_path / "file", seca_files("B"), force=True)
    assert (tmp_path / "file").read_bytes() == b"data"
    home = tmp_path / "home"
    put(home, {".bashrc": b"# mine\n"})
    monkeypatch.setenv("HOME", str(home))
    assert "home folder" in refusal(home, seca_files("B"), force=True)
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    (tmp_path / "a" / "keep.txt").write_bytes(b"keep")
    monkeypatch.chdir(work)
    assert "current folder" in refusal(tmp_path / "a", seca_files("B"), force=True)
    assert "current folder" in refusal(work, seca_files("B"), force=True)
    with pytest.raises(OutputError, match="root folder"):
        output.check_output_folder(Path("/"), force=True)


# --- failures are one line, and leave DIR as it was --------------------------------------------------------------

def test_a_parent_that_is_a_file_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "plain").write_bytes(b"x")
    with pytest.raises(OutputError, match="is not a folder"):
        write_folder(tmp_path / "plain" / "out", seca_files("A"))
    assert (tmp_path / "plain").read_bytes() == b"x"


def test_a_file_that_cannot_be_written_leaves_the_old_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """'No space left' while staging: the old folder stays, the staging folder is removed, one line."""
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    real_open = os.open

    def full_disk(path: object, flags: int, mode: int = 0o777, **kwargs: object) -> int:
        if "file_001" in str(path):
            raise OSError(28, "No space left on device", str(path))
        return real_open(path, flags, mode, **kwargs)

    monkeypatch.setattr(output.os, "open", full_disk)
    message = refusal(out, seca_files("B"))
    assert "No space left on device" in message and "left as it was" in message
    assert files_of(out) == seca_files("A")


@contextlib.contextmanager
def read_only(path: Path) -> Iterator[None]:
    """Make ``path`` unwritable: chmod 0555 for a normal user; root ignores modes, so chattr +i (immutable)."""
    if os.geteuid() != 0:
        path.chmod(0o555)
        try:
            yield
        finally:
            path.chmod(0o755)
        return
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(path)], capture_output=True,
                                                        check=False).returncode != 0:
        pytest.skip("running as root on a file system without chattr +i: cannot make a folder read-only")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)


def run_seca(*arguments: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([SECA, *map(str, arguments)], capture_output=True, text=True, timeout=CLI_TIMEOUT_S,
                          check=False, cwd=cwd)


def assert_one_line_exit_2(result: subprocess.CompletedProcess[str], *expected: str) -> None:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("seca generate: error: ")
    for text in expected:
        assert text in lines[0]
    assert "Traceback" not in result.stderr


@pytest.fixture(scope="module")
def cli_output(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One real `seca generate` (the reference hardware), copied by the CLI tests."""
    out = tmp_path_factory.mktemp("cli") / "generated"
    result = run_seca("generate", "--out", out)
    assert result.returncode == 0, result.stderr
    return out


def test_cli_names_a_user_file_and_force_replaces_it(cli_output: Path, tmp_path: Path) -> None:
    out = tmp_path / "generated"
    shutil.copytree(cli_output, out)
    (out / "numpy" / "tuning.py").write_bytes(b"GAIN = 3\n")
    before = snapshot(out)
    assert_one_line_exit_2(run_seca("generate", "--out", out), "numpy/tuning.py (unexpected)", "--force")
    assert snapshot(out) == before
    result = run_seca("generate", "--out", out, "--force")
    assert result.returncode == 0, result.stderr
    assert files_of(out) == files_of(cli_output)
    assert hidden_leftovers(out) == []


@pytest.mark.parametrize("which", ["folder", "parent"])
def test_cli_read_only_output_or_parent_is_one_line(cli_output: Path, tmp_path: Path, which: str) -> None:
    out = tmp_path / "work" / "generated"
    shutil.copytree(cli_output, out)
    before = snapshot(out.parent)
    with read_only(out if which == "folder" else out.parent):
        assert_one_line_exit_2(run_seca("generate", "--out", out), str(out))
    assert snapshot(out.parent) == before


def test_cli_symlink_output_is_one_line(cli_output: Path, tmp_path: Path) -> None:
    out = tmp_path / "real"
    shutil.copytree(cli_output, out)
    (tmp_path / "link").symlink_to(out)
    before = snapshot(out)
    assert_one_line_exit_2(run_seca("generate", "--out", tmp_path / "link", "--force"), "symlink")
    assert snapshot(out) == before and (tmp_path / "link").is_symlink()


def test_cli_parent_is_a_file_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "plain").write_bytes(b"x")
    assert_one_line_exit_2(run_seca("generate", "--out", tmp_path / "plain" / "out"), "is not a folder")


def test_an_unwritable_report_is_one_output_error(tmp_path: Path) -> None:
    """`seca audit --report FILE` writes through write_file_atomically: a folder or a file in the way."""
    (tmp_path / "plain").write_bytes(b"x")
    with pytest.raises(OutputError, match="not a folder"):
        write_file_atomically(tmp_path / "plain" / "audit.html", b"<html>")
    (tmp_path / "dir.html").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        write_file_atomically(tmp_path / "dir.html", b"<html>")
    write_file_atomically(tmp_path / "audit.html", b"<html>")
    assert (tmp_path / "audit.html").read_bytes() == b"<html>"


# --- leftovers of a killed run ---------------------------------------------------------------------------------

def test_leftovers_that_are_seca_s_are_cleaned_and_others_kept(tmp_path: Path) -> None:
    out = tmp_path / "out"
    write_folder(out, seca_files("A"))
    partial = {k: v for k, v in seca_files("X").items() if "001" not in k}  # a staging folder killed midway
    put(tmp_path / ".out.new-killed1", partial)
    put(tmp_path / ".out.new-killed2", {"manifest.json": b""})  # killed while writing the manifest
    (tmp_path / ".out.old-killed3").mkdir()
    put(tmp_path / ".out.new-foreign", {"manifest.json": seca_files("Y")["manifest.json"], "mine.txt": b"mine"})
    write_folder(out, seca_files("B"))
    assert hidden_leftovers(out) == [".out.new-foreign"]
    assert files_of(out) == seca_files("B")


def test_a_missing_folder_is_restored_from_its_retired_copy(tmp_path: Path) -> None:
    """The two-rename fallback killed between its renames: DIR is missing, .DIR.old-* complete."""
    out = tmp_path / "out"
    put(tmp_path / ".out.old-abc123", seca_files("A"))
    put(tmp_path / ".out.new-def456", seca_files("B"))
    with output.folder_lock(tmp_path):
        output.recover(out)
    assert files_of(out) == seca_files("A")
    assert hidden_leftovers(out) == []


# --- SIGKILL at random instants, and concurrent writers ----------------------------------------------------------

WRITER = textwrap.dedent("""
    import hashlib, json, sys
    from pathlib import Path
    from seca.files import output

    def files(tag):
        files = {f"d{i % 4}/f{i:03d}.bin": (tag * 4096)[:4096] for i in range(120)}
        document = {"generator": "seca", "files": {k: hashlib.sha256(v).hexdigest() for k, v in files.items()}}
        files["manifest.json"] = json.dumps(document).encode()
        return files

    out, mode = Path(sys.argv[1]), sys.argv[2]
    if mode == "renames":
        output.exchange = lambda first, second: False
    # fsync matters for power loss, not for SIGKILL (the page cache survives the process); without it a write
    # takes milliseconds and the kills land in every phase, the swap included, many times per process
    output.os.fsync = lambda handle: None
    sets = [files(b"A"), files(b"B")]
    print("ready", flush=True)
    i = 1 if output.read_manifest(out) == json.loads(sets[0]["manifest.json"])["files"] else 0
    while True:
        output.write_folder(out, sets[i % 2])
        i += 1
""")


def writer_sets() -> list[dict[str, bytes]]:
    namespace: dict[str, object] = {}
    exec(WRITER.split("out, mode =")[0], namespace)
    make = namespace["files"]
    return [make(b"A"), make(b"B")]  # type: ignore[operator]


@pytest.mark.parametrize("mode", ["exchange", "renames"])
def test_sigkill_at_random_instants_leaves_a_complete_folder(tmp_path: Path, mode: str) -> None:
    if mode == "exchange" and not output.exchange(tmp_path, tmp_path):  # the exchange of a path with itself
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    out = tmp_path / "out"
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    sets = writer_sets()
    rng = random.Random(10)
    seen = {"A": 0, "B": 0, "missing before recovery": 0}
    kills = 0
    existed = False
    deadline = time.monotonic() + KILL_BUDGET_S
    while kills < KILLS and time.monotonic() < deadline:
        process = subprocess.Popen([PYTHON, str(script), str(out), mode], stdout=subprocess.PIPE)
        assert process.stdout is not None and process.stdout.readline() == b"ready\n"
        time.sleep(rng.uniform(0.0, 0.08))
        process.send_signal(signal.SIGKILL)
        process.wait()
        kills += 1
        if not existed and not out.exists():
            continue  # killed before the first folder was in place
        existed = True
        if not out.exists():
            seen["missing before recovery"] += 1
            assert mode == "renames", "with the exchange DIR is never missing"
            with output.folder_lock(tmp_path):
                output.recover(out)
        state = files_of(out)
        assert state in sets, f"kill {kills}: DIR is neither complete set ({foreign_entries(out)[:3]})"
        seen["A" if state == sets[0] else "B"] += 1
    assert kills >= 20, f"only {kills} kills in {KILL_BUDGET_S} s"
    write_folder(out, sets[0])  # the next run cleans whatever the kills left
    assert hidden_leftovers(out) == [] and files_of(out) == sets[0]
    print(f"{mode}: {kills} kills, {seen}")


CONCURRENT = textwrap.dedent("""
    import hashlib, json, sys
    from pathlib import Path
    from seca.files import output

    tag = sys.argv[2].encode()
    files = {f"c/f{i}.txt": tag * (100 + i) for i in range(20)}
    document = {"generator": "seca", "files": {k: hashlib.sha256(v).hexdigest() for k, v in files.items()}}
    files["manifest.json"] = json.dumps(document).encode()
    output.write_folder(Path(sys.argv[1]), files)
""")


def test_concurrent_writers_all_succeed_and_leave_one_complete_folder(tmp_path: Path) -> None:
    out = tmp_path / "out"
    script = tmp_path / "concurrent.py"
    script.write_text(CONCURRENT)
    processes = [subprocess.Popen([PYTHON, str(script), str(out), f"w{i:02d}"], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE) for i in range(CONCURRENT_WRITERS)]
    results = [(p.wait(timeout=CLI_TIMEOUT_S), p.stderr.read()) for p in processes]  # type: ignore[union-attr]
    assert [r for r in results if r != (0, b"")] == []
    assert foreign_entries(out) == []
    assert sorted(os.listdir(tmp_path)) == ["concurrent.py", "out"]
    tags = {data[:3] for data in files_of(out).values() if not data.startswith(b"{")}
    assert len(tags) == 1  # every file from the same writer
