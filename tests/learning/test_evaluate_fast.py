"""Evaluation in NumPy, all tasks and episodes at once, and runs read without torch."""

from __future__ import annotations

import io
import json
import pickle
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
from modrobot.learning.mlsh.ptfile import read_arrays
from modrobot.learning.results.evaluate import Evaluator
from modrobot.learning.results.report import load_run, taskset_of
from tests.conftest import EXAMPLES

PRETRAINED = EXAMPLES / "pretrained"


def _same(arrays: object, tensors: object, where: str = "") -> None:
    if isinstance(tensors, torch.Tensor):
        assert isinstance(arrays, np.ndarray), where
        assert arrays.dtype == tensors.numpy().dtype, where
        assert arrays.shape == tuple(tensors.shape), where
        assert np.array_equal(arrays, tensors.numpy()), where
    elif isinstance(tensors, dict):
        assert isinstance(arrays, dict) and list(arrays) == list(tensors), where
        for key in tensors:
            _same(arrays[key], tensors[key], f"{where}/{key}")
    elif isinstance(tensors, (list, tuple)):
        assert isinstance(arrays, (list, tuple)) and len(arrays) == len(tensors), where
        for i, (a, t) in enumerate(zip(arrays, tensors, strict=True)):
            _same(a, t, f"{where}[{i}]")
    else:
        assert arrays == tensors, where


def test_checkpoints_read_without_torch_hold_torchs_numbers() -> None:
    """The pretrained checkpoint read as arrays: every tensor torch.load gives, same
    dtype, shape and values; and odd layouts (transposed, strided, empty, scalar)."""
    data = (PRETRAINED / "best.pt").read_bytes()
    _same(read_arrays(data), torch.load(io.BytesIO(data), weights_only=True))
    odd = {
        "t": torch.arange(12.0).reshape(3, 4).T,
        "s": torch.tensor(3.0),
        "e": torch.zeros(0, 3),
        "b": torch.tensor([True, False]),
        "step": torch.arange(10)[2:9:3],
        "d": torch.ones(2, dtype=torch.float64),
    }
    buf = io.BytesIO()
    torch.save(odd, buf)
    _same(read_arrays(buf.getvalue()), odd)


def test_anything_but_tensors_and_plain_data_is_refused(tmp_path: Path) -> None:
    buf = io.BytesIO()
    torch.save({"format": 1, "policy": {}, "x": Counter("ab")}, buf)
    with pytest.raises(pickle.UnpicklingError, match=r"collections\.Counter"):
        read_arrays(buf.getvalue())
    (tmp_path / "bad.pt").write_bytes(buf.getvalue())
    with pytest.raises(LearningError, match="not a modrobot checkpoint"):
        load_checkpoint(tmp_path / "bad.pt", arrays=True)
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(LearningError, match="corrupt"):
        load_checkpoint(tmp_path / "text.pt", arrays=True)


def test_a_hostile_archive_is_refused_unread() -> None:
    """A compressed entry far larger than the archive (a zip bomb) is refused before it is
    inflated; a tensor that starts outside its storage is refused, not read from the end."""
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("archive/data.pkl", pickle.dumps({"format": 1}))
        z.writestr("archive/data/0", bytes(50 * 10**6))
    assert len(buf.getvalue()) < 10**6
    with pytest.raises(pickle.UnpicklingError, match="larger than the archive"):
        read_arrays(buf.getvalue())
    from modrobot.learning.mlsh.ptfile import _rebuild_tensor_v2

    storage = np.arange(3.0)
    assert _rebuild_tensor_v2(storage, 2, (), ()) == 2.0
    for offset in (-1, 3):
        with pytest.raises(pickle.UnpicklingError, match="storage"):
            _rebuild_tensor_v2(storage, offset, (), ())
        with pytest.raises(pickle.UnpicklingError, match="storage"):
            _rebuild_tensor_v2(storage, offset, (1,), (1,))


def test_numpy_policy_acts_as_the_torch_hierarchy() -> None:
    """Mean actions and master choices of the NumPy policy (from arrays, no torch) equal
    the torch hierarchy's (to float32 rounding)."""
    _, hierarchy, state = load_run(PRETRAINED)
    policy = NumpyPolicy.from_state(load_checkpoint(PRETRAINED / "best.pt", arrays=True)["policy"])
    ts = taskset_of(load_run(PRETRAINED)[0])
    rng = np.random.default_rng(0)
    names = ts.task_names
    obs = np.stack([ts.reset(seed=i, options={"task": i % 4})[0] for i in range(8)])
    obs = obs + rng.normal(scale=0.01, size=obs.shape).astype(np.float32)
    om = np.stack([ts.obs_mask(i % 4) for i in range(8)]).astype(np.float32)
    am = np.stack([ts.action_mask(i % 4) for i in range(8)]).astype(np.float32)
    drivers = [names[i % 4] for i in range(8)]
    actions, current = policy.act(obs, om, am, drivers, np.zeros(8, dtype=np.int64), 0)
    for i in range(8):
        master = [hierarchy.masters[drivers[i]]]
        a_t, c_t = hierarchy.act(
            obs[i : i + 1], om[i : i + 1], am[i : i + 1], master, np.zeros(1, dtype=np.int64), 0
        )
        assert int(c_t[0]) == int(current[i])
        np.testing.assert_allclose(actions[i], a_t[0], rtol=1e-5, atol=1e-6)
    assert state["policy"]["k"] == policy.k


def test_batched_evaluation_is_the_per_environment_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """All tasks and episodes stepped in MuJoCo batches give the episodes of every
    environment stepped alone, to the bit."""
    from modrobot.learning.envs import reach_batch

    cfg, hierarchy, _ = load_run(PRETRAINED)
    ts = taskset_of(cfg)
    batched = Evaluator(ts, 2)
    with monkeypatch.context() as m:  # as without mujoco.batch: every environment alone
        m.setattr(reach_batch, "available", lambda: False)
        alone = Evaluator(ts, 2)
    assert batched.batch is not None and alone.batch is None
    a = batched.run(hierarchy, seed=3)
    b = alone.run(hierarchy, seed=3)
    for name in ts.task_names:
        for x, y in zip(a.episodes[name], b.episodes[name], strict=True):
            assert np.array_equal(x.ee, y.ee) and np.array_equal(x.subpolicies, y.subpolicies)
            assert x.final_distance == y.final_distance
    batched.close()


def test_batched_episodes_of_a_task_share_its_data_and_keep_their_numbers() -> None:
    """The episodes of a task stepped in the batches simulate in one MjData (each reset
    taken into the batch before the next), those recorded alone in their own: the
    numbers of an evaluation whose every episode has its own data, to the bit, and again
    when the environments are run a second time."""
    from modrobot.learning.results.evaluate import one_task_set

    cfg, hierarchy, _ = load_run(PRETRAINED)
    ts = taskset_of(cfg)
    shared = Evaluator(ts, 4, record=1)
    data = [env.task.data for env in shared.envs]
    for j, (k, e) in enumerate(shared.pairs):
        first = shared.pairs.index((k, 1))  # the task's first batched episode
        assert (data[j] is data[first]) == (e >= 1), (k, e)
    own = Evaluator(ts, 4, record=1)
    own.envs = [one_task_set(ts, own.index[k]) for k, _ in own.pairs]  # each its own data
    own.batch = type(own.batch)([own.envs[j] for j in own._batched], own.threads)
    assert len({id(env.task.data) for env in own.envs}) == len(own.envs)
    for seed in (3, 8):
        a, b = shared.run(hierarchy, seed=seed), own.run(hierarchy, seed=seed)
        for name in ts.task_names:
            for x, y in zip(a.episodes[name], b.episodes[name], strict=True):
                assert np.array_equal(x.ee, y.ee) and np.array_equal(x.subpolicies, y.subpolicies)
                assert x.final_distance == y.final_distance
                assert (x.q is None) == (y.q is None)
                if x.q is not None:
                    assert np.array_equal(x.q, y.q)
    shared.close()
    own.close()


def test_evaluate_cli_does_not_import_torch(tmp_path: Path) -> None:
    """`modrobot evaluate RUN --no-plots` never loads torch, and reports what the
    pretrained run's README states (every task within 0.03 mm)."""
    code = (
        "import sys\n"
        "from modrobot.cli import main\n"
        f"rc = main(['evaluate', {str(PRETRAINED)!r}, '--no-plots', '--json', '--episodes', '3',"
        f" '--out', {str(tmp_path / 'ev')!r}])\n"
        "assert rc == 0\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path
    ).stdout
    data = json.loads(out)
    assert [t["task"] for t in data["tasks"]] == ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]
    assert all(t["distance_mm_mean"] < 0.03 for t in data["tasks"])


def test_an_unchanged_policy_is_not_evaluated_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Frozen flat PPO (nothing the evaluation reads learns): one evaluation runs, every
    later periodic one reuses it; a learning run evaluates each time."""
    from modrobot.learning.mlsh.trainer import Trainer
    from modrobot.learning.results import evaluate as evaluate_mod
    from tests.learning.test_trainer import tiny_config

    calls: list[int] = []
    real = evaluate_mod.Evaluator.run

    def counted(self: Evaluator, *args: object, **kwargs: object) -> object:
        calls.append(1)
        return real(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(evaluate_mod.Evaluator, "run", counted)
    frozen = tiny_config(algorithm="ppo", freeze_subpolicies=True, eval_every=1, total_steps=80)
    Trainer(frozen, tmp_path / "frozen", progress=False).train()
    assert len(calls) == 1
    rows = (tmp_path / "frozen" / "metrics.csv").read_text().splitlines()[1:]
    assert len({r.split(",")[-2:][0] for r in rows}) == 1  # the same worst task each time
    calls.clear()
    learning = tiny_config(algorithm="ppo", eval_every=1, total_steps=80)
    Trainer(learning, tmp_path / "learning", progress=False).train()
    assert len(calls) == 4


def test_one_task_sets_start_and_step_as_the_whole_task_set() -> None:
    """Episode e of task i in its one-task set is the task set's own episode (reset with
    seed + 1000 i + e, stepped with TaskSet.step): the same observations to the bit."""
    from modrobot.learning.results.evaluate import one_task_set

    cfg, _, _ = load_run(PRETRAINED)
    whole = taskset_of(cfg)
    rng = np.random.default_rng(2)
    for i in range(len(whole.tasks)):
        alone = one_task_set(whole, i)
        a, info_a = alone.reset(seed=77 + 1000 * i, options={"task": 0})
        b, info_b = whole.reset(seed=77 + 1000 * i, options={"task": i})
        assert np.array_equal(a, b)
        assert np.array_equal(info_a["obs_mask"], info_b["obs_mask"])
        assert np.array_equal(info_a["action_mask"], info_b["action_mask"])
        for _ in range(5):
            act = rng.uniform(-1, 1, whole.max_dof).astype(np.float32)
            a, *_ = alone.step(act)
            b, *_ = whole.step(act)
            assert np.array_equal(a, b)


def test_one_task_sets_share_an_unperturbed_model_and_copy_a_perturbed_one() -> None:
    """Copies of unperturbed tasks simulate their task's compiled scene (nothing writes
    it); a perturbed task, which writes its model each episode, gets its own."""
    from modrobot.learning.envs.perturb import Perturbation
    from modrobot.learning.envs.reach import ReachTask
    from modrobot.learning.results.evaluate import one_task_set

    cfg, _, _ = load_run(PRETRAINED)
    whole = taskset_of(cfg)
    for i, task in enumerate(whole.tasks):
        assert one_task_set(whole, i).tasks[0].model is task.model
    t = whole.tasks[0]
    perturbed = ReachTask(t.assembly, t.target_fn, config=t.config, perturbation=Perturbation())
    assert perturbed.model is not t.model
    with pytest.raises(LearningError, match="needs its own"):
        ReachTask(
            t.assembly, t.target_fn, config=t.config, perturbation=Perturbation(), model=t.model
        )
