"""The rtneat command as a user meets it: bad input is one clear line and exit status 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import rtneat
from rtneat.cli import app

runner = CliRunner()
SMALL = ["--set", "run.reproductions=40", "--set", "population.size=12", "--quiet"]


def invoke(*args: str):
    return runner.invoke(app, list(args))


def test_list_names_every_shipped_experiment_with_a_description():
    result = invoke("list")
    assert result.exit_code == 0
    lines = result.output.strip().splitlines()
    names = {line.split()[0] for line in lines}
    assert {"xor2-empty", "xor2-connected", "xor3", "vector-agents"} <= names
    assert all(len(line.split(None, 1)) == 2 for line in lines)


def test_run_writes_its_files_and_prints_one_summary_line(tmp_path):
    out = tmp_path / "run"
    result = invoke("run", "xor2-connected", "--seed", "2", "--out", str(out), *SMALL)
    assert result.exit_code == 0, result.output
    assert len(result.stdout.strip().splitlines()) == 1  # stderr may say it compiled the core
    assert "xor2-connected seed 2" in result.stdout and "fitness.png" in result.stdout
    assert json.loads((out / "summary.json").read_text())["seed"] == 2


def test_run_refuses_to_overwrite_an_earlier_run_unless_asked(tmp_path):
    out = tmp_path / "run"
    assert invoke("run", "xor2-connected", "--out", str(out), *SMALL).exit_code == 0
    again = invoke("run", "xor2-connected", "--out", str(out), *SMALL)
    assert again.exit_code == 2 and "rtneat resume" in again.output
    assert invoke("run", "xor2-connected", "--out", str(out), "--overwrite", *SMALL).exit_code == 0


def test_resume_extends_a_finished_run_to_a_new_budget(tmp_path):
    out = tmp_path / "run"
    invoke("run", "xor2-connected", "--out", str(out), *SMALL, "--set", "run.stop_fitness=2")
    result = invoke("resume", str(out), "--reproductions", "60", "--quiet")
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["reproductions"] == 60


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("mutation.bogus=1", "mutation.bogus: unknown key"),
        ("bogus.key=1", "[bogus]: unknown section"),
        ("run.reproductions=many", "run.reproductions: 'many' is not an integer"),
        (
            "mutation.add_node_prob=1.7",
            "mutation.add_node_prob: 1.7 is not a probability in [0, 1]",
        ),
        ("population.size=1", "population.size: 1 must be at least 2"),
        ("network.activation=softmax", "network.activation: 'softmax' is not one of"),
        (
            "mutation.weight_mutation=all",
            "mutation.weight_mutation: 'all' is not one of 'one', 'each'",
        ),
        ("mutation.weight_gene_prob=1.5", "mutation.weight_gene_prob: 1.5 is not a probability"),
        ("mutation.weight_bound=-1", "mutation.weight_bound: -1 must be at least 0"),
        (
            "population.initial_weight_distribution=cauchy",
            "population.initial_weight_distribution: 'cauchy' is not one of 'normal', 'uniform'",
        ),
        ("runreproductions", "expected section.key=value"),
    ],
)
def test_a_bad_config_value_is_one_line_exit_2_and_leaves_no_output(tmp_path, override, fragment):
    out = tmp_path / "never"
    result = invoke("run", "xor3", "--out", str(out), "--set", override, "--quiet")
    assert result.exit_code == 2
    assert fragment in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert "Traceback" not in result.output
    assert not out.exists()


def test_an_unknown_experiment_name_lists_the_shipped_ones(tmp_path):
    result = invoke("run", "xor4", "--out", str(tmp_path / "x"))
    assert result.exit_code == 2 and "xor3" in result.output and "rtneat list" in result.output


def test_a_bad_toml_file_is_refused(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[run]\nreproductions = = 3\n")
    result = invoke("run", str(path), "--out", str(tmp_path / "x"))
    assert result.exit_code == 2 and "not valid TOML" in result.output


def test_a_user_file_copied_from_a_shipped_experiment_runs(tmp_path):
    from rtneat.experiments.registry import shipped

    path = tmp_path / "my-xor.toml"
    text = (
        shipped()["xor2-connected"].read_text().replace('name = "xor2-connected"', 'name = "mine"')
    )
    path.write_text(text)
    result = invoke("run", str(path), "--out", str(tmp_path / "r"), *SMALL)
    assert result.exit_code == 0 and result.output.startswith("mine seed 1")


def test_a_user_defined_boolean_function_evolves_without_code(tmp_path):
    path = tmp_path / "and.toml"
    path.write_text(
        '[task]\ntype = "truth_table"\ninputs = [[0, 0], [0, 1], [1, 0], [1, 1]]\n'
        "outputs = [[0], [0], [0], [1]]\n[run]\nreproductions = 300\nstop_fitness = 0.9\n"
    )
    result = invoke("run", str(path), "--out", str(tmp_path / "r"), "--quiet")
    assert result.exit_code == 0 and "and seed 1: solved" in result.output


def test_eval_prints_outputs_at_full_precision(tmp_path):
    out = tmp_path / "run"
    invoke("run", "xor2-connected", "--out", str(out), *SMALL)
    result = invoke("eval", str(out / "best.json"), "0", "1")
    assert result.exit_code == 0
    value = float(result.output.strip())
    assert repr(value) == result.output.strip() and 0.0 < value < 1.0
    wrong = invoke("eval", str(out / "best.json"), "1")
    assert wrong.exit_code == 2 and "2 inputs" in wrong.output


def test_show_draws_the_network(tmp_path):
    out = tmp_path / "run"
    invoke("run", "xor2-connected", "--out", str(out), *SMALL)
    result = invoke("show", str(out / "best.json"), "--out", str(tmp_path / "net.png"))
    assert result.exit_code == 0
    assert (tmp_path / "net.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_corrupt_genome_or_checkpoint_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "best.json"
    bad.write_text('{"format": "rtneat.genome", "version": 1, "nodes": [')
    result = invoke("eval", str(bad), "0")
    assert result.exit_code == 2 and "corrupt or truncated" in result.output
    (tmp_path / "checkpoint.json").write_text("{}")
    result = invoke("resume", str(tmp_path))
    assert result.exit_code == 2 and "not an rtneat checkpoint" in result.output


def test_the_console_script_reports_errors_without_a_traceback(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "rtneat", "run", "xor3", "--set", "speciation.c3=-1"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
        env={**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1])},
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == ["error: speciation.c3: -1 must be at least 0"]
    assert not (tmp_path / "runs").exists()


def test_ctrl_c_keeps_a_consistent_checkpoint_and_resume_finishes_the_run_exactly(tmp_path):
    import signal
    import time

    env = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1])}
    # Long enough (~2 s in the core) that the signal lands mid-run, not in the final writes.
    args = ["--set", "run.stop_fitness=2", "--set", "run.reproductions=40000", "--quiet"]
    straight = tmp_path / "straight"
    assert invoke("run", "xor2-connected", "--out", str(straight), *args).exit_code == 0
    out = tmp_path / "interrupted"
    process = subprocess.Popen(
        [sys.executable, "-m", "rtneat", "run", "xor2-connected", "--out", str(out), *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )

    def checkpointed() -> int:  # reproductions in the latest checkpoint (written atomically)
        try:
            return json.loads((out / "checkpoint.json").read_text())["population"]["reproductions"]
        except (OSError, ValueError, KeyError):
            return 0

    deadline = time.monotonic() + 120  # the first checkpoint past reproduction 0: mid-run
    while checkpointed() == 0 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    if process.returncode == 0:  # finished before the signal arrived: nothing to resume
        pytest.skip("the run finished before it could be interrupted")
    assert process.returncode == 130 and "rtneat resume" in stderr
    done = json.loads((out / "summary.json").read_text())["reproductions"]
    assert 0 < done < 40000
    assert invoke("resume", str(out), "--quiet").exit_code == 0
    for name in ("metrics.csv", "best.json"):
        assert (out / name).read_bytes() == (straight / name).read_bytes()


def test_the_game_window_without_arcade_is_one_line_naming_the_viewer_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "arcade", None)  # import arcade -> ImportError
    monkeypatch.delitem(sys.modules, "rtneat.game.viewer", raising=False)
    result = invoke("game", "game-circle-100", "--ticks", "5")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "error: the game window needs Arcade: pip install 'rtneat[viewer]' "
        "(or use --headless --ticks T)"
    ]


def test_eval_takes_negative_inputs_and_errors_keep_colons_as_typed(tmp_path):
    out = tmp_path / "run"
    assert invoke("run", "xor2-connected", "--out", str(out), *SMALL).exit_code == 0
    result = invoke("eval", str(out / "best.json"), "0.3", "-0.7")
    assert result.exit_code == 0, result.output
    assert len(result.stdout.split()) == 1 and float(result.stdout)
    typed = invoke("run", "a:b:c", "--out", str(tmp_path / "x"))
    assert typed.exit_code == 2 and "'a:b:c'" in typed.output


def test_a_genome_path_that_is_not_a_regular_file_is_refused_not_read(tmp_path):
    fifo = tmp_path / "best.json"
    os.mkfifo(fifo)  # a read would block forever
    result = invoke("eval", str(fifo), "1", "0")
    assert result.exit_code == 2 and "not a regular file" in result.output
    assert invoke("show", str(tmp_path), "--out", str(tmp_path / "a.png")).exit_code == 2


def test_a_run_solved_by_its_initial_population_reports_the_time_it_took(tmp_path):
    out = tmp_path / "run"
    result = invoke("run", "xor2-connected", "--out", str(out), *SMALL, "--set",
                    "run.stop_fitness=0.0")  # fmt: skip
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solved"] and summary["reproductions"] == 0 and summary["wall_s"] > 0
