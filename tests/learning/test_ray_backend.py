"""Ray backend: the same numbers as the local backend, replaced workers, resume across
backends, the CLI options and their errors. One local Ray instance (2 CPUs) for the file."""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import ray
import torch

from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.rollout import ray_backend
from modrobot.learning.rollout.collectors import LocalCollector
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster
from modrobot.learning.rollout.ray_backend import RayCollector, split_envs
from tests.conftest import EXAMPLES, ROOT
from tests.learning.test_trainer import TINY, tiny_config

ITERATIONS = 5
"""Iterations of the runs here: 3 environments x 10 steps each, 150 steps."""
LEARNT = ("policy", "stored_masters", "workers", "sub_opt", "critic_opt", "ret_rms", "returns")
"""The parts of a checkpoint that training produces (not wall times or versions)."""


def config() -> TrainConfig:
    """3 environments, so that 2 workers get uneven slices (2 + 1)."""
    return tiny_config(num_envs=3, envs_per_task=1, total_steps=30 * ITERATIONS)


def first_collection_after(iteration: int, cfg: TrainConfig) -> int:
    """The iteration whose collection first runs after ``on_iteration`` of ``iteration``:
    the next one, or the one after it when the next batch was collected during this
    iteration's evaluation (``overlap_eval``)."""
    prefetched = cfg.overlap_eval and iteration % cfg.eval_every == 0
    return iteration + 2 if prefetched else iteration + 1


@pytest.fixture(scope="module")
def ray_instance() -> Iterator[Any]:
    """A local Ray instance with 2 CPUs, no dashboard, no usage reports."""
    saved = os.environ.get("RAY_USAGE_STATS_ENABLED")
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    ray.init(
        num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING
    )
    yield ray
    ray.shutdown()
    if saved is None:
        os.environ.pop("RAY_USAGE_STATS_ENABLED", None)
    else:
        os.environ["RAY_USAGE_STATS_ENABLED"] = saved


@pytest.fixture(scope="class")
def collector(ray_instance: Any) -> Iterator[RayCollector]:
    """Two Ray workers for :func:`config` (environments 0-1 and 2), shared by the tests of
    a class (every iteration resets the environments, so a collector serves any number of
    runs), and closed after them, which frees the 2 CPUs for the CLI's own workers."""
    c = RayCollector(config(), workers=2)
    yield c
    c.close()


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The reference: the local backend, with a copy of each iteration's checkpoint."""
    run = tmp_path_factory.mktemp("local")

    def keep(row: dict[str, Any]) -> None:
        shutil.copy(run / "checkpoint.pt", run / f"iteration{row['iteration']}.pt")

    Trainer(config(), run, progress=False, on_iteration=keep).train()
    return run


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Equal to the bit: tensors, arrays, numbers, and containers of them."""
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def assert_same_training(run: Path, reference: Path, name: str = "checkpoint.pt") -> None:
    """The two checkpoints hold the same learnt state, to the bit."""
    got, want = load_checkpoint(run / name), load_checkpoint(reference / name)
    assert got["iteration"] == want["iteration"]
    for key in LEARNT:
        assert_same(got[key], want[key], key)


def metrics_column(run: Path, column: str) -> list[str]:
    lines = (run / "metrics.csv").read_text().splitlines()
    index = lines[0].split(",").index(column)
    return [line.split(",")[index] for line in lines[1:]]


def test_a_worker_steps_its_environments_compiled_as_the_local_trainer() -> None:
    """A Ray worker's environments step with the compiled kernels, loaded before it
    reports ready (its first collection does not wait for them)."""
    from modrobot.learning.envs import _step_kernel

    worker = ray_backend.RolloutWorker(config(), range(0, 2))
    assert worker.ready()["error"] is None
    batch = worker.envs.batch
    assert batch is not None and batch.compiled
    assert _step_kernel._WARM
    worker.envs.close()


def test_split_envs_is_contiguous_ordered_and_even() -> None:
    """Slices cover the environments in order, their sizes differing by at most one."""
    for n in range(1, 13):
        for w in range(1, n + 1):
            slices = split_envs(n, w)
            assert [e for s in slices for e in s] == list(range(n))
            sizes = [len(s) for s in slices]
            assert len(sizes) == w and max(sizes) - min(sizes) <= 1
    for bad in (0, 4):
        with pytest.raises(LearningError, match=r"--workers: expected 1 to num_envs \(3\)"):
            split_envs(3, bad)


class TestTwoWorkers:
    """Runs on two Ray workers, beside the local backend's reference run."""

    def test_collect_gives_the_local_collectors_arrays_to_the_bit(
        self, collector: RayCollector
    ) -> None:
        """Every array of a Ray collection (the workers step compiled) equals
        LocalCollector's, stepping in NumPy and compiled (values, dtypes, shapes), with
        uneven slices, over two iterations."""
        cfg = config()
        local = LocalCollector(cfg, collector.horizon)
        local_compiled = LocalCollector(cfg, collector.horizon, compiled=True)
        policy = Hierarchy.create(
            local.envs.obs_dim,
            local.envs.act_dim,
            cfg.k,
            cfg.macro_duration,
            16,
            8,
            -0.5,
            "residual",
        )
        obs = np.random.default_rng(0).normal(size=(50, local.envs.obs_dim))
        policy.normalizer.update(obs, np.ones_like(obs))  # not the identity
        actor = NumpyActor(policy.subs, policy.critic)
        masters: list[NumpyMaster | None] = [
            NumpyMaster(policy.new_master()),
            None,
            NumpyMaster(policy.new_master()),
        ]
        assert collector.slices == [range(0, 2), range(2, 3)]
        for iteration in (0, 7):
            want = local.collect([0, 3, 1], actor, masters, policy.normalizer, iteration)
            got = collector.collect([0, 3, 1], actor, masters, policy.normalizer, iteration)
            also = local_compiled.collect([0, 3, 1], actor, masters, policy.normalizer, iteration)
            assert got.keys() == want.keys() == also.keys()
            for key in want:
                assert got[key].dtype == want[key].dtype == also[key].dtype, key
                assert np.array_equal(got[key], want[key]), key
                assert np.array_equal(also[key], want[key]), key
        local.close()
        local_compiled.close()

    def test_a_ray_run_ends_with_the_local_runs_weights(
        self, collector: RayCollector, local_run: Path, tmp_path: Path
    ) -> None:
        """Same seed, same config: a run on 2 Ray workers ends exactly as the local run
        (every learnt tensor at atol=0, and the same training metrics)."""
        Trainer(config(), tmp_path, progress=False, collector=collector).train()
        assert_same_training(tmp_path, local_run)
        for column in ("train_distance_mm", "policy_loss", "value_loss", "eval_worst_mm"):
            assert metrics_column(tmp_path, column) == metrics_column(local_run, column), column

    @pytest.mark.parametrize("setting", ["overlap_collect", "compiled_policy"])
    def test_a_run_collecting_beside_the_update_or_acting_compiled_ends_as_the_local_one(
        self, collector: RayCollector, tmp_path: Path, setting: str
    ) -> None:
        """With overlap_collect (each batch collected on a thread during the previous
        update, by the policy one update old) or compiled_policy (the workers and the
        local collector act with the compiled kernels), a run on 2 Ray workers ends with
        the local run's learnt state and metrics, to the bit."""
        cfg = dataclasses.replace(config(), **{setting: True})
        Trainer(cfg, tmp_path / "local", progress=False).train()
        Trainer(cfg, tmp_path / "ray", progress=False, collector=collector).train()
        assert_same_training(tmp_path / "ray", tmp_path / "local")
        for column in ("train_distance_mm", "policy_loss", "eval_worst_mm"):
            assert metrics_column(tmp_path / "ray", column) == metrics_column(
                tmp_path / "local", column
            )

    def test_dead_workers_are_replaced_and_the_run_is_unchanged(
        self,
        collector: RayCollector,
        local_run: Path,
        tmp_path: Path,
        caplog: pytest.LogCaptureFixture,
    ) -> None:
        """A worker killed by Ray after iteration 2 and one whose process is SIGKILLed after
        iteration 3 are replaced; the run ends with the uninterrupted run's weights, every
        iteration has its metrics row, and the checkpoint written before the kill is intact."""
        killed: list[Any] = []

        def kill(row: dict[str, Any]) -> None:
            if row["iteration"] == 2:
                shutil.copy(tmp_path / "checkpoint.pt", tmp_path / "before_kill.pt")
                killed.append(collector.actors[0])
                ray.kill(collector.actors[0])
            if row["iteration"] == 3:
                pid = ray.get(collector.actors[1].ready.remote())["pid"]
                killed.append(collector.actors[1])
                os.kill(pid, signal.SIGKILL)

        with caplog.at_level(logging.WARNING, logger="modrobot.learning.rollout.ray_backend"):
            Trainer(
                config(), tmp_path, progress=False, on_iteration=kill, collector=collector
            ).train()
        died = [r.getMessage() for r in caplog.records if "died in iteration" in r.getMessage()]
        assert len(died) == 2, died
        cfg = config()
        first, second = first_collection_after(2, cfg), first_collection_after(3, cfg)
        assert f"ray worker 0 (environments 0-1) died in iteration {first}" in died[0]
        assert f"ray worker 1 (environments 2-2) died in iteration {second}" in died[1]
        assert all(a is not k for a, k in zip(collector.actors, killed, strict=True))
        assert_same_training(tmp_path, local_run)
        assert metrics_column(tmp_path, "iteration") == [str(i) for i in range(1, ITERATIONS + 1)]
        before = load_checkpoint(tmp_path / "before_kill.pt")
        want = load_checkpoint(local_run / "iteration2.pt")
        assert before["iteration"] == 2
        for key in LEARNT:
            assert_same(before[key], want[key], key)

    def test_a_worker_dying_too_often_stops_the_run_with_its_checkpoint_intact(
        self, collector: RayCollector, local_run: Path, tmp_path: Path
    ) -> None:
        """With no retries left, a dead worker stops the run with a clear error; the run
        resumes from the checkpoint before it and ends as the uninterrupted run."""

        def kill(row: dict[str, Any]) -> None:
            if row["iteration"] == 2:
                ray.kill(collector.actors[1])

        collector.max_retries = 0
        try:
            trainer = Trainer(
                config(), tmp_path, progress=False, on_iteration=kill, collector=collector
            )
            seen = first_collection_after(2, config())
            with pytest.raises(
                LearningError, match=rf"ray worker 1 .* died 1 times in iteration {seen}"
            ):
                trainer.train()
        finally:
            collector.max_retries = 3
        # the last iteration finished before the one that saw the death is checkpointed
        assert load_checkpoint(tmp_path / "checkpoint.pt")["iteration"] == seen - 1
        Trainer(config(), tmp_path, resume=True, progress=False, collector=collector).train()
        assert_same_training(tmp_path, local_run)

    @pytest.mark.parametrize("first", ["local", "ray"])
    def test_a_run_resumes_on_the_other_backend(
        self, first: str, collector: RayCollector, local_run: Path, tmp_path: Path
    ) -> None:
        """A run stopped after 2 iterations on one backend and resumed on the other ends as
        the uninterrupted run: the backend is no setting of the checkpoint."""
        backends = {"local": None, "ray": collector}
        second = backends["ray" if first == "local" else "local"]

        def stop(row: dict[str, Any]) -> None:
            if row["iteration"] == 2:
                raise KeyboardInterrupt

        part = Trainer(
            config(), tmp_path, progress=False, on_iteration=stop, collector=backends[first]
        )
        with pytest.raises(KeyboardInterrupt):
            part.train()
        Trainer(config(), tmp_path, resume=True, progress=False, collector=second).train()
        assert_same_training(tmp_path, local_run)


def test_cli_trains_on_ray_as_it_trains_locally(ray_instance: Any, tmp_path: Path) -> None:
    """`modrobot train --backend ray --workers 2` ends with the weights of the local run,
    and leaves a Ray instance it did not start running."""
    config_file = str(EXAMPLES / "mlsh_scara.yaml")
    assert main(["train", config_file, "--out", str(tmp_path / "local"), *TINY]) == 0
    args = ["--backend", "ray", "--workers", "2"]
    assert main(["train", config_file, "--out", str(tmp_path / "ray"), *TINY, *args]) == 0
    assert_same_training(tmp_path / "ray", tmp_path / "local")
    assert ray.is_initialized()


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--workers", "2"], "--workers and --address need --backend ray"),
        (["--backend", "ray", "--workers", "3"], "the Ray cluster has 2 CPUs"),
        (["--backend", "ray", "--workers", "0"], r"--workers: expected 1 to num_envs \(2\)"),
        (["--backend", "ray", "--address", "nowhere"], "expected HOST:PORT"),
        (["--backend", "ray", "--address", "127.0.0.1:PORT"], "no Ray cluster reachable"),
    ],
)
def test_cli_rejects_bad_ray_options_in_one_line(
    args: list[str], message: str, ray_instance: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """Bad worker counts and unreachable addresses exit 2 with one line saying what."""
    args = [a.replace("PORT", str(closed_port())) for a in args]
    assert main(["train", str(EXAMPLES / "mlsh_scara.yaml"), *TINY, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert re.search(message, err), err


def test_a_worker_that_cannot_build_its_task_sets_says_where_and_why(ray_instance: Any) -> None:
    """Task files missing where a worker runs are one error naming the worker, its node
    and the file; the started workers are released (the next test gets the CPUs)."""
    cfg = tiny_config(tasks="/nonexistent/tasks.yaml")
    with pytest.raises(LearningError) as info:
        RayCollector(cfg, workers=2)
    message = str(info.value)
    assert re.fullmatch(
        r"ray worker 0 \(environments 0-0\) on \S+: /nonexistent/tasks.yaml: no such file",
        message,
    ), message
    assert cpus_freed()


def test_a_worker_that_dies_while_starting_says_why(
    ray_instance: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A worker process that fails before it can report (modrobot missing on its node,
    say) is one error ending with the cause, and the workers are released."""

    class Unimportable(ray_backend.RolloutWorker):
        def __init__(self, cfg: TrainConfig, env_ids: range) -> None:
            raise ModuleNotFoundError("No module named 'modrobot'")

    monkeypatch.setattr(ray_backend, "RolloutWorker", Unimportable)
    with pytest.raises(LearningError) as info:
        RayCollector(tiny_config(), workers=2)
    assert str(info.value) == (
        "ray worker 0 (environments 0-0): died while starting "
        "(ModuleNotFoundError: No module named 'modrobot')"
    )
    assert cpus_freed()


def cpus_freed(timeout: float = 10.0) -> bool:
    """Whether both CPUs of the Ray instance are free within ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if ray.available_resources().get("CPU", 0) == 2:
            return True
        time.sleep(0.1)
    return False


def test_cli_without_ray_installed_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """--backend ray without the ray package exits 2 naming the extra to install."""
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main(["train", str(EXAMPLES / "mlsh_scara.yaml"), *TINY, "--backend", "ray"]) == 2
    assert "pip install 'modrobot[ray]'" in capsys.readouterr().err


def test_cli_starts_and_stops_its_own_ray_instance(tmp_path: Path) -> None:
    """Without a running Ray, `--backend ray` starts a local instance for the run and shuts
    it down at the end."""
    code = (
        "import ray; from modrobot.cli import main; "
        f"assert main(['train', {str(EXAMPLES / 'mlsh_scara.yaml')!r}, '--out', "
        f"{str(tmp_path / 'run')!r}, *{TINY!r}, '--backend', 'ray', '--workers', '1']) == 0; "
        "print('still up' if ray.is_initialized() else 'shut down')"
    )
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "shut down"
    assert load_checkpoint(tmp_path / "run" / "checkpoint.pt")["iteration"] == 6


def test_ray_failing_to_start_or_join_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """When Ray cannot start or join (`--address auto` with no Ray on the machine, say),
    the error names the address and Ray's reason in one line."""
    monkeypatch.setattr(ray, "is_initialized", lambda: False)

    def no_cluster(**kwargs: Any) -> None:
        raise ConnectionError("Could not find any running Ray instance.\nPlease specify ...")

    monkeypatch.setattr(ray, "init", no_cluster)
    with pytest.raises(LearningError) as info:
        ray_backend.connect("auto")
    assert str(info.value) == (
        "--address: could not start or join Ray at auto "
        "(Could not find any running Ray instance. Please specify ...)"
    )


def test_the_local_backend_does_not_import_ray(tmp_path: Path) -> None:
    """A local training run never loads the ray package."""
    code = (
        "import sys; from modrobot.cli import main; "
        f"assert main(['train', {str(EXAMPLES / 'mlsh_scara.yaml')!r}, '--out', "
        f"{str(tmp_path / 'run')!r}, *{TINY!r}]) == 0; "
        "print('ray loaded' if 'ray' in sys.modules else 'no ray')"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "no ray"


def test_the_join_keeps_each_environments_distance_and_values_the_joined_batch() -> None:
    """The join of the workers' slices: each environment's final distance as its worker's
    collect averaged it, and the critic's values at every step and at the end evaluated
    on the joined batch (as one slice's collect evaluates them), not on each part."""
    policy = Hierarchy.create(3, 2, 2, 5, 8, 8, -0.5, "residual")
    actor = NumpyActor(policy.subs, policy.critic)
    rng = np.random.default_rng(2)
    parts = [
        {
            "x": rng.normal(size=(4, n, 3)).astype(np.float32),
            "omask": np.ones((n, 3), dtype=np.float32),
            "last_x": rng.normal(size=(n, 3)).astype(np.float32),
            "final_distance": rng.uniform(0.0, 0.1, n),
        }
        for n in (1, 2)
    ]
    out = RayCollector._join(RayCollector.__new__(RayCollector), [dict(p) for p in parts], actor)
    want = np.concatenate([p["final_distance"] for p in parts])
    assert np.array_equal(out["final_distance"], want)
    last_x = np.concatenate([p["last_x"] for p in parts])
    assert np.array_equal(out["last_value"], actor.value(last_x))
    x = np.concatenate([p["x"] for p in parts], axis=1)
    assert np.array_equal(out["value"], np.stack([actor.value(x[t].copy()) for t in range(4)]))
