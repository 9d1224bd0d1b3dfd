"""Output folders and the machine's environment: no data loss, one line, exit status 2.

Every ``--out`` refuses, before computing, a folder holding files the workbench did not write
(the user's files stay byte for byte), a path that is a file, an empty path; write failures
(a full disk, simulated here) leave no temporary behind; an unreadable study, a closed or full
stdout and a results path that is a file are one line with exit status 2.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workbench.commands.cli import main
from workbench.errors import ParameterError
from workbench.results.outputs import check_output, write_folder
from workbench.results.record import Result
from workbench.results.store import ReportPaths, ensure_writable, remove_leftovers
from workbench.study.model import DEFAULT_STUDY, load_study

ROOT = Path(__file__).resolve().parents[2]


def _user_folder(tmp_path: Path) -> Path:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("precious")
    (folder / "data").mkdir()
    (folder / "data" / "run1.csv").write_text("1,2,3")
    return folder


def _unchanged(folder: Path) -> None:
    assert (folder / "thesis.tex").read_text() == "precious"
    assert (folder / "data" / "run1.csv").read_text() == "1,2,3"
    assert sorted(p.name for p in folder.iterdir()) == ["data", "thesis.tex"]


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--scenario", "fig2", "--out"],
        ["worstcase", "--controller", "fixed", "--out"],
        ["export", "--format", "json", "--out"],
    ],
)
def test_every_out_refuses_a_users_folder_before_computing(argv, tmp_path, capsys) -> None:
    folder = _user_folder(tmp_path)
    assert main([*argv, str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out must be a new or empty folder" in err
    assert "'data'" in err or "'thesis.tex'" in err
    _unchanged(folder)
    file = tmp_path / "notes.txt"
    file.write_text("keep")
    assert main([*argv, str(file)]) == 2
    assert "(an existing file)" in capsys.readouterr().err and file.read_text() == "keep"
    assert main([*argv, ""]) == 2
    assert "--out must be a folder path, got ''" in capsys.readouterr().err


def test_run_and_report_refuse_a_users_folder(tmp_path, capsys) -> None:
    reports = tmp_path / "reports"
    reports.mkdir()
    folder = _user_folder(reports)
    (reports / "paper").symlink_to(folder)  # the study's report folder is the user's
    for command in (["run", "--no-pdf"], ["report", "--no-pdf"]):
        assert main([*command, "--out", str(reports)]) == 2
        assert "--out must be a new or empty folder" in capsys.readouterr().err
    _unchanged(folder)


def test_a_saved_result_is_replaced_but_not_a_result_with_user_files(tmp_path) -> None:
    result = Result.create("x", {"v": 1.0}, arrays={"a": np.arange(3.0)})
    result.save(tmp_path / "r")
    (tmp_path / "r" / "figures").mkdir()
    result.save(tmp_path / "r")  # an earlier result (and its figures) is ours to replace
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == [
        "arrays.npz",
        "figures",
        "result.json",
    ]
    (tmp_path / "r" / "notes.md").write_text("mine")
    with pytest.raises(ParameterError, match="'notes.md'"):
        result.save(tmp_path / "r")
    assert (tmp_path / "r" / "notes.md").read_text() == "mine"


def test_a_full_disk_is_one_line_and_leaves_no_temporary(tmp_path, monkeypatch) -> None:
    def full(tmp: Path) -> None:
        (tmp / "part").write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    target = check_output(tmp_path / "out")
    with pytest.raises(ParameterError, match=r"--out must be a writable folder with free space"):
        write_folder(target, full)
    assert list(tmp_path.iterdir()) == []  # neither the target nor a .out.XXXXXXXX folder

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    from workbench.results import record

    monkeypatch.setattr(record, "write_npz", no_space)  # what Result.save writes arrays with
    with pytest.raises(ParameterError, match="No space left on device"):
        Result.create("x", {}).save(tmp_path / "res")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_a_really_full_disk_during_export(tmp_path, capsys) -> None:
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)])
    if mounted.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        assert main(["export", "--format", "c", "--out", str(disk / "exp")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and "internal error" not in err
        assert list(disk.iterdir()) == []  # no export/.exp.XXXXXXXX left behind
    finally:
        subprocess.run(["umount", str(disk)])


def test_leftover_temporaries_are_removed_and_user_dotfiles_kept(tmp_path) -> None:
    paths = ReportPaths.for_study("paper", tmp_path)
    for folder in (paths.root, paths.results, paths.export):
        folder.mkdir(parents=True, exist_ok=True)
    (paths.export / ".casadi.a1b2c3d4").mkdir()  # an export killed mid-way
    (paths.results / ".simulate-fig2.old.1234").mkdir()
    (paths.results / ".manifest.json.zz_9abcd").write_text("")
    (paths.root / ".gitignore").write_text("*.pdf")  # the user's
    remove_leftovers(paths)
    assert list(paths.export.iterdir()) == [] and list(paths.results.iterdir()) == []
    assert (paths.root / ".gitignore").read_text() == "*.pdf"


def test_a_results_path_that_is_a_file(tmp_path, capsys) -> None:
    root = tmp_path / "paper"
    root.mkdir()
    (root / "results").write_text("not a folder")
    with pytest.raises(ParameterError, match="'results' is a file|results' is a file"):
        ensure_writable(root)
    assert main(["run", "--out", str(tmp_path), "--no-pdf"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_an_unreadable_study_is_one_line(tmp_path, monkeypatch, capsys) -> None:
    study = tmp_path / "s.toml"
    study.write_text(DEFAULT_STUDY.read_text())

    def denied(self: Path) -> bytes:
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", denied)
    assert main(["modes", str(study)]) == 2
    err = capsys.readouterr().err
    assert err == f"workbench: error: study must be a readable TOML file, got '{study}' " + (
        "(Permission denied)\n"
    )


def test_an_environment_oserror_anywhere_is_exit_2(monkeypatch, capsys) -> None:
    import workbench.commands.modes as modes

    def read_only(**kwargs):
        raise OSError(errno.EROFS, "Read-only file system", "/somewhere/cache")

    monkeypatch.setattr(modes, "command", read_only)
    assert main(["modes"]) == 2
    assert capsys.readouterr().err == (
        "workbench: error: '/somewhere/cache' could not be read or written "
        "(Read-only file system)\n"
    )


# A command with real output, without the computation: modes.command returns a fixed result.
QUICK = (
    "import sys, workbench.commands.modes as m; from workbench.results.record import Result; "
    "m.command = lambda **kw: Result.create('modes', {'x': list(range(20000))}); "
    "from workbench.commands.cli import main; sys.exit(main(['modes', '--json']))"
)


def test_a_closed_or_full_stdout_from_a_real_process() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-c", QUICK]
    with open("/dev/full", "w") as full:
        proc = subprocess.run(argv, stdout=full, stderr=subprocess.PIPE, text=True, env=env)
    assert proc.returncode == 2
    assert (
        proc.stderr == "workbench: error: stdout could not be written (No space left on device)\n"
    )
    head = subprocess.Popen(["head", "-c1"], stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    proc = subprocess.run(argv, stdout=head.stdin, stderr=subprocess.PIPE, text=True, env=env)
    assert head.stdin is not None and head.stdout is not None
    head.stdin.close()
    assert head.stdout.read() == b"{"
    head.wait()
    assert proc.returncode == 2
    assert proc.stderr == (
        "workbench: error: stdout was closed before the output was written (broken pipe)\n"
    )


def test_an_output_file_never_replaces_a_users_file(tmp_path) -> None:
    from workbench.results.outputs import check_output_file

    mine = tmp_path / "study.toml"
    mine.write_text("# my study")
    with pytest.raises(ParameterError, match="must be a new file or one the workbench wrote"):
        check_output_file(mine)
    assert mine.read_text() == "# my study"
    assert check_output_file(mine, ours=lambda p: True) == mine
    with pytest.raises(ParameterError, match=r"\(an existing folder\)"):
        check_output_file(tmp_path)
    with pytest.raises(ParameterError, match="must be a file path, got ''"):
        check_output_file("")
    with pytest.raises(ParameterError, match=r"\(an existing file\)"):
        check_output_file(mine / "below.toml")  # its folder would be a file
    assert check_output_file(tmp_path / "new" / "x.toml") == tmp_path / "new" / "x.toml"
    assert not (tmp_path / "new").exists()  # checked, not created


def test_report_without_saved_results_creates_nothing(tmp_path, capsys) -> None:
    reports = tmp_path / "reports"
    assert main(["report", "--out", str(reports), "--no-pdf"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "workbench: error: study results must exist under "
        f"{str(reports / 'paper' / 'results')!r}, got none (run `workbench run` first)\n"
    )
    assert not reports.exists()
    reports.mkdir()  # an existing, empty reports folder stays empty
    assert main(["report", "--out", str(reports), "--no-pdf"]) == 2
    assert "study results must exist" in capsys.readouterr().err
    assert list(reports.iterdir()) == []


def test_design_refuses_a_users_files_before_designing(tmp_path, monkeypatch, capsys) -> None:
    import workbench.design.retune as design_command

    def designed(*args: object, **kwargs: object) -> None:
        raise AssertionError("the design ran before --out was checked")

    monkeypatch.setattr(design_command, "design", designed)
    monkeypatch.setattr(design_command, "_design", designed)  # what `workbench design` runs
    mine = tmp_path / "mine.toml"
    mine.write_text("# my own study\n")
    assert main(["design", "--out", str(mine)]) == 2
    assert "--out must be a new file or one the workbench wrote" in capsys.readouterr().err
    assert mine.read_text() == "# my own study\n"
    notes = tmp_path / "new.json"  # the result file beside a new study file is the user's
    notes.write_text('{"mine": true}')
    assert main(["design", "--out", str(tmp_path / "new.toml")]) == 2
    assert f"got {str(notes)!r} (it exists" in capsys.readouterr().err
    assert notes.read_text() == '{"mine": true}' and not (tmp_path / "new.toml").exists()
    # an earlier redesign (its .json written by the workbench) may be replaced
    earlier = tmp_path / "earlier.toml"
    earlier.write_text("# a redesign\n")
    earlier.with_suffix(".json").write_text('{"redesign_hash": "x", "provenance": {}}')
    with pytest.raises(AssertionError, match="the design ran"):
        design_command.retune(study=load_study(), out=earlier)


def _tiny_modes(*, study) -> Result:
    """A modal step's result of the documented shape, instantly (the report is what is tested)."""
    hz = [1.21, 7.59, 21.3]
    freqs = {"hz": hz, "rad_s": [2 * np.pi * f for f in hz]}
    return Result.create("modes", {"elements": 6, "bare": freqs, "with_patches": freqs})


class _FullDisk:
    """``os`` for :mod:`workbench.results.outputs`, whose *fail_at*-th opened file hits ENOSPC
    half-way through its payload; everything else is the real ``os``."""

    def __init__(self, fail_at: int) -> None:
        self.fail_at, self.opened, self.payloads = fail_at, 0, []

    def __getattr__(self, name: str):
        return getattr(os, name)

    def fdopen(self, fd: int, mode: str):
        self.opened += 1
        handle = os.fdopen(fd, mode)
        if self.opened != self.fail_at:
            return handle
        disk = self

        class Half:
            def __enter__(self):
                return self

            def __exit__(self, *exc) -> None:
                handle.close()

            def write(self, payload: bytes) -> int:
                disk.payloads.append(payload)
                handle.write(payload[: len(payload) // 2])
                handle.flush()
                raise OSError(errno.ENOSPC, "No space left on device")

        return Half()


@pytest.fixture(scope="module")
def _first_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of one instant step with its page and PDF, rendered once for the module (a PDF
    takes seconds); each test below works on its own copy."""
    from workbench.pipeline.run import Step, run

    study = load_study()
    reports = tmp_path_factory.mktemp("first-report") / "reports"
    steps = [Step("modes", "Modal analysis", "modes", (_tiny_modes,), study)]
    run(study, out=reports, steps=steps, quiet=True)
    return reports


@pytest.mark.parametrize("fail_at", [1, 2], ids=["page", "pdf"])
def test_a_full_disk_during_report_leaves_the_previous_report_intact(
    fail_at, tmp_path, monkeypatch, capsys, _first_report
) -> None:
    """The page and the PDF are replaced together or not at all: a disk that fills up while
    either is written leaves both previous files byte for byte, and no temporary beside them."""
    import shutil

    import workbench.results.outputs as outputs

    study = load_study()
    reports = tmp_path / "reports"
    shutil.copytree(_first_report, reports)  # the report a first run left (no paths inside)
    paths = ReportPaths.for_study(study.name, reports)
    before = {p.name: p.read_bytes() for p in (paths.html, paths.pdf)}
    assert before["index.html"].startswith(b"<!doctype html>") and before["report.pdf"][:5] == (
        b"%PDF-"
    )
    listing = sorted(p.name for p in paths.root.iterdir())
    # a marker only the previous page holds: the new rendering cannot give these bytes back
    paths.html.write_bytes(before["index.html"] + b"<!-- previous -->")
    before["index.html"] = paths.html.read_bytes()
    disk = _FullDisk(fail_at)
    monkeypatch.setattr(outputs, "os", disk)
    assert main(["report", "--out", str(reports)]) == 2
    *shown, err = capsys.readouterr().err.splitlines()
    assert all(line.startswith("[report 0/1] ") for line in shown), shown  # its progress
    assert "with free space (No space left on device)" in err and "Traceback" not in err, err
    assert disk.opened == fail_at and len(disk.payloads) == 1  # the failure did happen there
    assert {p.name: p.read_bytes() for p in (paths.html, paths.pdf)} == before
    assert sorted(p.name for p in paths.root.iterdir()) == listing  # no .index.html.XXXX left
    monkeypatch.setattr(outputs, "os", os)  # the disk has room again: the report is replaced
    assert main(["report", "--out", str(reports)]) == 0
    assert paths.html.read_bytes() != before["index.html"]
    assert paths.pdf.read_bytes()[:5] == b"%PDF-"
