"""Fuzzing the real `rtneat` command in a subprocess (issue 12, "Tests").

Hypothesis generates `--set` values (wrong types, out of range, NaN, huge, negative, unknown
keys), whole TOML files (and bytes that are not TOML), checkpoint mutations and interruptions.
Whatever it tries, the command must:

- exit with status 0 or 2 (130 after an interruption it was sent);
- never print "Traceback";
- leave no directory after a refusal, and a run directory intact when resume refuses;
- resume an interrupted run to files equal to a straight run's, or refuse it.

`make test` runs few examples (the file takes well under a minute on 2 cores);
`make fuzz` sets RTNEAT_FUZZ_EXAMPLES (many more) and runs the slow cases marked `slow`:
signals at start-up, a full tmpfs, a read-only mount, concurrent writers.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import string
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import rtneat
from rtneat.config import section_types

FUZZ = int(os.environ.get("RTNEAT_FUZZ_EXAMPLES", "0"))
ENV = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1]), "RTNEAT_NO_NUMBA": "1"}
BASE = ["--set", "run.reproductions=30", "--set", "population.size=12", "--quiet"]
TIMEOUT_S = 120  # a hang is a failure, not a slow test
# Keys whose valid values only cost time (a bigger population, a longer budget): fuzzed with
# small or invalid values only, so an accepted run stays fast.
COSTLY = {"run.reproductions", "population.size", "population.target_species"}
slow = pytest.mark.slow


def fuzz_settings(default: int) -> settings:
    return settings(
        max_examples=max(default, FUZZ),
        deadline=None,
        derandomize=not FUZZ,  # CI: the same cases every time; `make fuzz`: new ones
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rtneat", *args],
        env=ENV,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )


def assert_clean(result: subprocess.CompletedProcess[str], allowed: tuple[int, ...] = (0, 2)):
    output = result.stdout + result.stderr
    assert result.returncode in allowed, output
    assert "Traceback" not in output, output
    if result.returncode == 2:
        lines = result.stderr.strip().splitlines()
        assert lines and lines[-1].startswith("error: "), output


# -- --set values ------------------------------------------------------------------------------

KNOWN_KEYS = [
    f"{section}.{name}"
    for section, cls in section_types().items()
    for name in cls.__dataclass_fields__
]


def toml_float(value: float) -> str:
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


VALUES = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70).map(str),
    st.integers(min_value=-3, max_value=300).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(toml_float),
    st.floats(min_value=-2.0, max_value=2.0).map(repr),
    st.booleans().map(lambda b: "true" if b else "false"),
    st.text(max_size=12).map(json.dumps),
    st.lists(st.floats(-3, 3), max_size=3).map(lambda xs: "[" + ", ".join(map(repr, xs)) + "]"),
    st.sampled_from(
        [
            "1e308",
            "-1e308",
            "5e-324",
            "-0.0",
            "9223372036854775808",
            "2e19",
            '"auto"',
            '"../../x"',
            '"a/b"',
            '""',
            "[[0.0, 1.0]]",
            "{a = 1}",
            "[",
            "nan",
            "-inf",
        ]
    ),  # fmt: skip
    st.text(alphabet=string.printable, max_size=10),
)
KEYS = st.one_of(
    st.sampled_from(KNOWN_KEYS),
    st.builds(
        "{}.{}".format,
        st.sampled_from([*section_types(), "bogus"]),
        st.text(alphabet=string.ascii_lowercase + "_", min_size=1, max_size=10),
    ),
    st.text(alphabet=string.printable, max_size=12),  # not even section.key
)


def costly(key: str, value: str) -> bool:
    """A valid but expensive value (the run would only take long); invalid ones stay in."""
    if key not in COSTLY:
        return False
    try:
        number = float(tomllib.loads(f"v = {value}")["v"])
    except (tomllib.TOMLDecodeError, TypeError, ValueError, RecursionError):
        return False
    return 300 < number <= 2**62


@fuzz_settings(8)
@given(st.lists(st.tuples(KEYS, VALUES), min_size=1, max_size=3))
def test_fuzzed_set_values_exit_0_or_2_and_leave_nothing_after_a_refusal(overrides):
    assume(not any(costly(k, v) for k, v in overrides))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        sets = [arg for k, v in overrides for arg in ("--set", f"{k}={v}")]
        result = cli("run", "xor2-connected", "--out", str(out), *BASE, *sets, cwd=Path(tmp))
        assert_clean(result)
        if result.returncode == 2:
            assert not out.exists()
            assert not (Path(tmp) / "runs").exists()
        else:
            assert json.loads((out / "summary.json").read_text())["reproductions"] <= 300


# -- python tasks: the keys that name and transform a user's fitness ---------------------------

PYTHON_TASK = [
    "--set", 'task.type="python"', "--set", "task.inputs=2", "--set", "task.outputs=1",
    "--set", 'task.fitness="fitness_examples:misbehaving"', "--set", "run.stop_fitness=0.98",
]  # fmt: skip
PYTHON_KEYS = [f"task.{key}" for key in
               ("type", "inputs", "outputs", "fitness", "fitness_transform", "fitness_offset",
                "fitness_scale")]  # fmt: skip
FITNESS_NAMES = st.sampled_from(
    [
        '"fitness_examples:xor3"', '"fitness_examples:xor3_minus_one"', '"fitness_examples:nope"',
        '"fitness_examples:XOR3_EXPECTED"', '"no_such_module:f"', '"os:getcwd"', '"a:b:c"',
        '":f"', '"m:"', '""', '"offset"', '"softplus"', '"none"',
    ]
)  # fmt: skip


@fuzz_settings(8)
@given(
    st.lists(st.tuples(st.sampled_from(PYTHON_KEYS), st.one_of(VALUES, FITNESS_NAMES)), max_size=3),
    st.sampled_from(["", "raise", "nan", "negative", "text"]),
)
def test_fuzzed_python_tasks_exit_0_or_2_and_leave_nothing_after_a_refusal(overrides, action):
    """A fitness that cannot be imported, raises, or returns what is not a raw fitness, and
    every bad value of the task's keys: one line and exit 2, before or during the run, and
    no directory left behind."""
    sets = [arg for k, v in overrides for arg in ("--set", f"{k}={v}")]
    tests = str(Path(__file__).parent)
    env = {**ENV, "PYTHONPATH": os.pathsep.join([ENV["PYTHONPATH"], tests]),
           "RTNEAT_TEST_AT": "25", "RTNEAT_TEST_DO": action}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        result = subprocess.run(
            [sys.executable, "-m", "rtneat", "run", "xor2-connected", "--out", str(out), *BASE,
             *PYTHON_TASK, *sets],
            env=env, cwd=tmp, capture_output=True, text=True, timeout=TIMEOUT_S,
        )  # fmt: skip
        assert_clean(result)
        if result.returncode == 2:
            assert not out.exists()
        else:
            assert json.loads((out / "summary.json").read_text())["reproductions"] <= 300


# -- whole TOML files ----------------------------------------------------------------------------

SCALARS = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.integers(min_value=-3, max_value=100),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=10),
    st.lists(st.floats(-2, 2), max_size=3),
    st.lists(st.lists(st.integers(0, 1), min_size=1, max_size=3), max_size=4),
)


@st.composite
def configs(draw: st.DrawFn) -> dict[str, Any]:
    from rtneat.experiments.registry import shipped

    data = tomllib.loads(shipped()["xor2-connected"].read_text())
    data["run"]["reproductions"] = 30
    data["population"]["size"] = 12
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from([*section_types(), "bogus"]))
        fields = list(section_types().get(section, object).__dict__.get("__dataclass_fields__", {}))
        key = draw(st.sampled_from(fields) if fields and draw(st.booleans()) else st.just("odd"))
        value = draw(SCALARS)
        if f"{section}.{key}" in COSTLY and isinstance(value, int | float):
            assume(not 300 < value <= 2**62)
        data.setdefault(section, {})
        if isinstance(data[section], dict):
            data[section][key] = value
    return data


@fuzz_settings(5)
@given(st.one_of(configs().map(tomli_w.dumps).map(str.encode), st.binary(max_size=64)))
def test_fuzzed_toml_files_exit_0_or_2_and_leave_nothing_after_a_refusal(content):
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "mine.toml", Path(tmp) / "run"
        path.write_bytes(content)
        result = cli("run", str(path), "--out", str(out), "--quiet", cwd=Path(tmp))
        assert_clean(result)
        if result.returncode == 2:
            assert not out.exists()


# -- checkpoint mutations ----------------------------------------------------------------------

_cache: dict[str, Path] = {}


def base_run() -> Path:
    """One finished run to mutate copies of (made once per session)."""
    if "base" not in _cache:
        root = Path(tempfile.mkdtemp(prefix="rtneat-fuzz-"))
        out = root / "base"
        args = ["--set", "run.checkpoint_every=20", "--set", "run.reproductions=60",
                "--set", "run.stop_fitness=2", "--set", "population.size=12"]  # fmt: skip
        assert_clean(cli("run", "xor2-connected", "--out", str(out), "--quiet", *args))
        _cache["base"] = out
    return _cache["base"]


def leaves(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value in a JSON document (containers included)."""
    found = [path]
    if isinstance(data, dict):
        for key, value in data.items():
            found += leaves(value, (*path, key))
    elif isinstance(data, list):
        for index, value in enumerate(data[:6]):  # the first entries are enough to reach
            found += leaves(value, (*path, index))
    return found


def reseal(data: dict[str, Any]) -> bool:
    """Renew the content digest as rtneat computes it; False when NaN makes that impossible."""
    content = {k: v for k, v in data.items() if k != "digest"}
    try:
        text = json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except ValueError:
        return False
    data["digest"] = hashlib.sha256(text.encode()).hexdigest()
    return True


JSON_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.integers(min_value=-2, max_value=60),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.just([]),
    st.just({}),
)


@fuzz_settings(6)
@given(st.data())
def test_fuzzed_checkpoints_resume_cleanly_or_are_refused_leaving_the_run_intact(data):
    base = base_run()
    checkpoint = json.loads((base / "checkpoint.json").read_text())
    paths = [p for p in leaves(checkpoint) if p and p[0] not in ("rtneat_version", "format")]
    path = data.draw(st.sampled_from(paths))
    parent = checkpoint
    for key in path[:-1]:
        parent = parent[key]
    before = parent[path[-1]]
    if data.draw(st.booleans()):
        after: Any = data.draw(JSON_VALUES)
        parent[path[-1]] = after
    else:
        del parent[path[-1]]
        after = KeyError
    assume(after != before)
    sealed = data.draw(st.booleans()) and reseal(checkpoint)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        shutil.copytree(base, run_dir)
        (run_dir / "checkpoint.json").write_text(json.dumps(checkpoint))
        files = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
        result = cli("resume", str(run_dir), "--reproductions", "80", "--quiet")
        assert_clean(result)
        if not sealed:  # an edited checkpoint whose digest no longer matches is never trusted
            assert result.returncode == 2, f"{path} = {after!r} resumed"
        if result.returncode == 2:
            assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == files


# -- interruptions -------------------------------------------------------------------------------

LONG = ["--set", "run.reproductions=1500", "--set", "run.stop_fitness=2",
        "--set", "population.size=12", "--set", "run.checkpoint_every=100", "--quiet"]  # fmt: skip


def straight_run() -> Path:
    if "straight" not in _cache:
        out = Path(tempfile.mkdtemp(prefix="rtneat-fuzz-")) / "straight"
        assert_clean(cli("run", "xor2-connected", "--out", str(out), *LONG))
        _cache["straight"] = out
    return _cache["straight"]


def interrupt(args: list[str], signum: int, delay: float) -> subprocess.CompletedProcess[str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "rtneat", *args],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=TIMEOUT_S)
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)


@fuzz_settings(2)
@given(
    st.sampled_from([signal.SIGINT, signal.SIGTERM, signal.SIGKILL]),
    st.floats(min_value=1.0, max_value=4.0),
)
def test_an_interrupted_run_resumes_equal_to_a_straight_one_or_is_refused(signum, delay):
    straight = straight_run()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        killed = interrupt(["run", "xor2-connected", "--out", str(out), *LONG], signum, delay)
        if signum == signal.SIGINT:
            assert_clean(killed, (0, 2, 130))
        resumed = cli("resume", str(out), "--quiet")
        assert_clean(resumed)
        if resumed.returncode == 0:
            for name in ("metrics.csv", "best.json"):
                assert (out / name).read_bytes() == (straight / name).read_bytes(), name
            assert not [p for p in out.iterdir() if ".tmp" in p.name]


# -- slow cases: `make fuzz` -----------------------------------------------------------------------


@slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay", [0.3, 0.5, 0.7, 0.9, 1.2])  # after the interpreter's own start
def test_a_signal_at_start_up_never_prints_a_traceback(tmp_path, signum, delay):
    result = interrupt(
        ["run", "xor2-connected", "--out", str(tmp_path / "r"), *LONG], signum, delay
    )
    assert "Traceback" not in result.stderr, result.stderr


@contextmanager
def tmpfs(tmp_path: Path, size: str, read_only: bool = False) -> Iterator[Path]:
    """A small tmpfs mounted for the test, unmounted whatever happens (needs root)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    options = f"size={size}" + (",ro" if read_only else "")
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(disk)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"mounting a tmpfs needs root (mount said: {mounted.stderr.decode().strip()})")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], check=False)


@slow
def test_a_full_disk_is_one_line_and_leaves_no_directory(tmp_path):
    with tmpfs(tmp_path, "64k") as disk:
        result = cli(
            "run", "xor3", "--out", str(disk / "run"), "--quiet", "--set", "run.reproductions=400"
        )
        assert_clean(result)
        assert result.returncode == 2 and "No space left on device" in result.stderr
        assert not (disk / "run").exists()


@slow
def test_a_read_only_filesystem_is_refused_before_any_work(tmp_path):
    with tmpfs(tmp_path, "1m", read_only=True) as disk:
        result = cli("run", "xor2-connected", "--out", str(disk / "run"), *BASE)
        assert_clean(result)
        assert result.returncode == 2 and "not writable" in result.stderr
        result = cli("show", "best.json", "--out", str(disk / "net.png"))
        assert result.returncode == 2 and "not writable" in result.stderr


@slow
def test_concurrent_runs_into_one_directory_leave_one_whole_run(tmp_path):
    out = tmp_path / "run"
    args = ["run", "xor2-connected", "--out", str(out), *BASE]
    processes = [
        subprocess.Popen(
            [sys.executable, "-m", "rtneat", *args],
            env=ENV,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )  # fmt: skip
        for _ in range(4)
    ]
    results = [p.communicate(timeout=TIMEOUT_S) for p in processes]
    codes = sorted(p.returncode for p in processes)
    assert codes.count(0) >= 1 and set(codes) <= {0, 2}, results
    assert all("Traceback" not in err for _, err in results)
    assert json.loads((out / "summary.json").read_text())["reproductions"] == 30
    assert not [p for p in out.iterdir() if ".tmp" in p.name]
