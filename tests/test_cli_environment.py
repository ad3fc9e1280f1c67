"""What the environment makes fail is one line, exit 2, checked before any work, and leaves
nothing half-made (issue 12, "What must hold" 2 and 5)."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import rtneat
from rtneat.cli import app

SMALL = ["--set", "run.reproductions=40", "--set", "population.size=12", "--quiet"]
ENV = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1]), "RTNEAT_NO_NUMBA": "1"}


def refused(*args: str) -> str:
    result = CliRunner().invoke(app, list(args))
    assert result.exit_code == 2, result.output
    assert (
        "Traceback" not in result.output
        and result.exception is None
        or isinstance(result.exception, SystemExit)
    )
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    return lines[0]


def test_a_negative_seed_is_refused_by_name(tmp_path):
    assert "--seed: -1" in refused(
        "run", "xor2-connected", "--seed", "-1", "--out", str(tmp_path / "r")
    )
    assert not (tmp_path / "r").exists()


def test_out_naming_a_file_or_an_overlong_name_is_refused_before_any_work(tmp_path):
    (tmp_path / "file").write_text("mine")
    assert "exists and is not a directory" in refused(
        "run", "xor2-connected", "--out", str(tmp_path / "file"), *SMALL
    )
    assert (tmp_path / "file").read_text() == "mine"
    assert "longer than" in refused(
        "run", "xor2-connected", "--out", str(tmp_path / ("n" * 300)), *SMALL
    )


def test_show_out_must_be_a_png_in_an_existing_directory(tmp_path):
    genome = tmp_path / "never-read.json"  # checked before the genome is even read
    assert "must end in .png" in refused("show", str(genome), "--out", str(tmp_path / "net.txt"))
    assert "no directory" in refused("show", str(genome), "--out", str(tmp_path / "no" / "n.png"))


def test_a_bad_gif_path_is_refused_before_the_game_runs(tmp_path):
    line = refused(
        "game", "--headless", "--ticks", "5", "--gif", str(tmp_path / "no" / "a.gif"),
        "--out", str(tmp_path / "g"),
    )  # fmt: skip
    assert "--gif" in line and not (tmp_path / "g").exists()
    assert "must end in .gif" in refused(
        "game", "--headless", "--ticks", "5", "--gif", str(tmp_path / "a.png")
    )


def test_a_full_disk_is_one_line_and_leaves_no_directory(tmp_path, monkeypatch):
    import rtneat.io.jsonio as jsonio

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "r"))

    monkeypatch.setattr(jsonio.tempfile, "mkstemp", full)
    line = refused("run", "xor2-connected", "--out", str(tmp_path / "r"), *SMALL)
    assert "No space left on device" in line
    assert not (tmp_path / "r").exists()


def test_non_utf8_and_deeply_nested_inputs_are_one_line(tmp_path):
    (tmp_path / "bad.toml").write_bytes(b"\xff\xfe[run]\n")
    assert "not UTF-8" in refused("run", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "r"))
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    assert "nested too deeply" in refused("eval", str(tmp_path / "deep.json"), "0")
    assert "nested too deeply" in refused(
        "run", "xor2-connected", "--set", "run.reproductions=" + "[" * 5000 + "]" * 5000
    )


def test_resume_refuses_a_directory_another_process_is_writing(tmp_path):
    from rtneat.io.rundir import locked

    out = tmp_path / "r"
    assert (
        CliRunner().invoke(app, ["run", "xor2-connected", "--out", str(out), *SMALL]).exit_code == 0
    )
    with locked(out):
        assert "another rtneat process is writing" in refused("resume", str(out), "--quiet")


def test_ctrl_c_in_a_headless_game_writes_its_metrics_summary_and_final_frame(tmp_path):
    out = tmp_path / "g"
    game = subprocess.Popen(
        [sys.executable, "-m", "rtneat", "game", "--headless", "--ticks", "10000000", "--agents",
         "20", "--out", str(out)],
        env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(8)  # past start-up, well inside the ticks
    game.send_signal(signal.SIGINT)
    _, stderr = game.communicate(timeout=60)
    assert game.returncode == 130, stderr
    assert "Traceback" not in stderr and f"written to {out}" in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert 0 < summary["ticks"] < 10_000_000
    assert (out / "metrics.csv").read_text().startswith("tick,")
    assert (out / "final.png").read_bytes()[:4] == b"\x89PNG"
    assert not [p for p in out.iterdir() if ".tmp" in p.name]


def test_the_default_output_directory_never_escapes_runs(tmp_path):
    from rtneat.experiments.registry import shipped

    text = shipped()["xor2-connected"].read_text()
    (tmp_path / "x.toml").write_text(text.replace('name = "xor2-connected"', 'name = "../../x"'))
    assert "experiment.name: '../../x' is not a plain name" in refused(
        "run", str(tmp_path / "x.toml")
    )


@pytest.mark.parametrize("value", ["-1", "9223372036854775808"])
def test_resume_budget_out_of_range_is_refused(tmp_path, value):
    assert "--reproductions" in refused("resume", str(tmp_path), "--reproductions", value)


def test_a_gif_whose_frames_exceed_the_memory_is_refused_before_the_game_runs(tmp_path):
    line = refused(
        "game", "--headless", "--ticks", "100000", "--gif", str(tmp_path / "a.gif"),
        "--gif-every", "1", "--set", "game.width=10000", "--set", "game.height=10000",
        "--out", str(tmp_path / "g"),
    )  # fmt: skip
    assert line.startswith("error: --gif: 2000 frames of 10000×10000 px need about")
    assert not (tmp_path / "g").exists()
