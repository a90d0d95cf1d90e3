"""ReachTask: spaces derived from the assembly, real velocities, rewards, determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import modrobot.learning as ml
from modrobot import Assembly
from modrobot.errors import LearningError
from modrobot.learning import Perturbation, ReachConfig, ReachTask, RewardConfig
from modrobot.learning.envs.reach import reward_of
from tests.conftest import EXAMPLES, ROBOT_EXAMPLES

O_4DOF = [0.3325683, 0.0657366, 0.4868]


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_every_example_passes_check_env(path) -> None:
    """gymnasium's env checker accepts the task of every example."""
    env = ReachTask(path)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (env.assembly.dof,)


def test_layout_names_every_slice(scara4: Assembly) -> None:
    """The observation holds q, qdot, servo targets, ee error and ee velocity, labelled."""
    env = ReachTask(scara4, target=O_4DOF)
    lay = env.layout
    assert [f.name for f in lay.fields] == ["q", "qdot", "ctrl", "ee_error", "ee_velocity"]
    assert lay.size == 3 * 4 + 6 == env.observation_space.shape[0]
    assert lay.labels[5] == "qdot[j2_joint]"
    obs, info = env.reset(seed=0)
    parts = lay.split(obs)
    np.testing.assert_allclose(parts["ee_error"], info["ee_position"] - O_4DOF, atol=1e-6)
    np.testing.assert_allclose(parts["q"], env.q, atol=1e-6)


def test_end_effector_velocity_is_real(scara4: Assembly) -> None:
    """ee_velocity is the end effector's velocity (it matches the finite difference of
    its position over a physics step), not J times q as in the original environment."""
    env = ReachTask(scara4, target=O_4DOF, config={"substeps": 1})
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.ones(4))
    _, _, _, _, info0 = env.step(np.ones(4))
    obs1, _, _, _, info1 = env.step(np.ones(4))
    dt = env.model.opt.timestep
    fd = (info1["ee_position"] - info0["ee_position"]) / dt
    vel = env.layout.split(obs1)["ee_velocity"]
    np.testing.assert_allclose(vel, fd, atol=0.02 * np.abs(fd).max() + 1e-4)
    jq = env.kinematics.jacobian(env.q)[:3] @ env.q
    assert np.linalg.norm(vel - jq) > 0.1 * np.linalg.norm(vel)


def test_delta_actions_are_bounded_increments(scara4: Assembly) -> None:
    """In delta mode an action of 1 raises each joint target by max_delta, clipped to the
    limits; in absolute mode -1 and 1 are the joint limits."""
    env = ReachTask(scara4, target=O_4DOF, config={"max_delta": 0.05})
    obs, _ = env.reset(seed=2, options={"q": [0, 0, 0, 3.13]})
    obs, *_ = env.step(np.ones(4))
    ctrl = env.layout.split(obs)["ctrl"]
    np.testing.assert_allclose(ctrl, [0.05, 0.05, 0.05, 3.14], atol=1e-6)
    absolute = ReachTask(scara4, target=O_4DOF, config={"action_mode": "absolute"})
    absolute.reset(seed=2)
    obs, *_ = absolute.step(np.array([-1, 1, 0, 0.5]))
    np.testing.assert_allclose(
        absolute.layout.split(obs)["ctrl"], [-3.14, 3.14, 0, 1.57], atol=1e-6
    )


def test_relative_actions_move_from_the_joints_positions(scara4: Assembly) -> None:
    """In relative mode an action sets each target max_delta times the action from the
    joint's position at the time (not from the last target), clipped to the limits."""
    env = ReachTask(scara4, target=O_4DOF, config={"action_mode": "relative"})
    env.reset(seed=2, options={"q": [0.3, -0.2, 0.1, 3.12]})
    env.step(np.array([0.5, -0.5, 0.0, 1.0]))
    q = env.q.copy()
    obs, *_ = env.step(np.array([1.0, 0.0, -1.0, 1.0]))
    want = np.minimum(q + np.array([1.0, 0.0, -1.0, 1.0]) * env.step_size, env.upper)
    np.testing.assert_allclose(env.layout.split(obs)["ctrl"], want, atol=1e-6)
    assert want[3] == env.upper[3]


@pytest.mark.parametrize("mode", ["delta", "relative"])
def test_a_late_step_adds_up_in_delta_mode_only(scara4: Assembly, mode: str) -> None:
    """A controller that asks each joint for the whole remaining error every control
    period, under one step of latency: in relative mode the joints settle on the goal
    (each action moves from where the joint is); in delta mode they swing about it, as
    each action adds to targets the servos have not reached yet (they lag by a few
    periods) and to the one still in flight."""
    goal = np.array([0.4, -0.3, 0.05, 0.5])
    p = Perturbation(
        kp_scale=(1, 1), damping_scale=(1, 1), mass_scale=(1, 1), obs_noise=0.0, action_latency=1
    )
    env = ReachTask(scara4, target=O_4DOF, perturbation=p, config={"action_mode": mode})
    env.reset(seed=0, options={"q": [0.0, 0.0, 0.0, 0.0]})
    errors = []
    for _ in range(200):
        env.step(np.clip((goal - env.q) / env.step_size, -1, 1))
        errors.append(np.abs(env.q - goal).max())
    late = max(errors[-20:])
    if mode == "relative":
        assert late < 1e-6
    else:
        assert late > 1e-2


def test_observed_targets_are_the_arm_at_its_servo_targets(scara4: Assembly) -> None:
    """With observe_targets the error and the Jacobian are those of the arm at its servo
    targets (Pinocchio's forward kinematics and Jacobian there, the oracle), while the arm
    lags behind them under one step of latency; the reward and the distance stay the
    real end effector's; at rest the observation is the measured one."""
    p = Perturbation(
        kp_scale=(1, 1), damping_scale=(1, 1), mass_scale=(1, 1), obs_noise=0.0, action_latency=1
    )
    config = {"joint_features": True, "observe_targets": True}
    env = ReachTask(scara4, target=O_4DOF, perturbation=p, config=config)
    env.reset(seed=4)
    kin, lay = env.kinematics, env.layout
    action = np.array([1.0, -1.0, 0.5, 1.0])
    for _ in range(5):
        obs, reward, _, _, info = env.step(action)
    parts = lay.split(obs.astype(np.float64))
    ctrl = env.joint_state()
    targets = np.array([ctrl[n][2] for n in scara4.joint_names])
    at_targets = kin.position(targets, env.ee_frame) - env.target
    np.testing.assert_allclose(parts["ee_error"], at_targets, atol=1e-6)
    columns = kin.jacobian(targets, env.ee_frame)[:3]
    np.testing.assert_allclose(parts["jacobian"].reshape(4, 3), columns.T, atol=1e-6)
    measured = info["ee_position"] - env.target
    assert np.linalg.norm(measured - at_targets) > 1e-2  # the arm is far behind
    assert info["distance"] == pytest.approx(np.linalg.norm(measured))
    d = info["distance"]
    assert reward == pytest.approx(reward_of(d, action, measured, env.config))
    plain = ReachTask(scara4, target=O_4DOF, config={"joint_features": True})

    def at_rest(task: ReachTask) -> np.ndarray:
        task.reset(seed=4)
        for _ in range(150):
            obs = task.step(np.zeros(4))[0]
        return obs

    np.testing.assert_allclose(at_rest(env), at_rest(plain), atol=1e-6)


def test_rewards_have_the_documented_shapes() -> None:
    """Precision reward: -d - 0.1 log(d + 1e-4); seed reward: -rmse + 1 inside 5 mm rmse."""
    cfg = ReachConfig()
    err = np.array([0.003, -0.004, 0.0])
    d = float(np.linalg.norm(err))
    a = np.zeros(3)
    assert reward_of(d, a, err, cfg) == pytest.approx(-d - 0.1 * np.log(d + 1e-4))
    seed = ReachConfig(reward=RewardConfig(shape="seed"))
    rmse = float(np.sqrt(np.mean(err**2)))
    assert reward_of(d, a, err, seed) == pytest.approx(-rmse + 1.0)
    far = err * 10
    assert reward_of(float(np.linalg.norm(far)), a, far, seed) == pytest.approx(
        -float(np.sqrt(np.mean(far**2)))
    )
    assert reward_of(0.001, a, err, cfg) > reward_of(0.002, a, err, cfg)


def test_step_reward_matches_reward_of(scara3: Assembly) -> None:
    """The reward a step returns is reward_of its distance."""
    env = ReachTask(scara3, target=[0.3325683, 0.0657366, 0.3746])
    env.reset(seed=3)
    a = np.array([0.3, -0.2, 0.1])
    _, r, _, _, info = env.step(a)
    err = info["ee_position"] - info["target"]
    assert r == pytest.approx(reward_of(info["distance"], a, err, env.config))


def test_same_seed_same_trajectory(scara4: Assembly) -> None:
    """Two tasks reset with the same seed and given the same actions agree exactly."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(30, 4))
    runs = []
    for _ in range(2):
        env = ReachTask(scara4, target="random")
        obs, _ = env.reset(seed=42)
        trace = [obs]
        for a in actions:
            trace.append(env.step(a)[0])
        runs.append(np.array(trace))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = ReachTask(scara4, target="random")
    assert not np.array_equal(other.reset(seed=43)[0], runs[0][0])


def test_random_targets_are_reachable(scara4: Assembly) -> None:
    """Random targets are end-effector positions at random joint values: the SCARA's height."""
    env = ReachTask(scara4, target="random")
    for seed in range(5):
        _, info = env.reset(seed=seed)
        assert info["target"][2] == pytest.approx(0.4868, abs=1e-9)
        assert np.linalg.norm(info["target"][:2]) < 1.0


def test_truncation_and_optional_termination(scara3: Assembly) -> None:
    """Episodes truncate at max_steps; they terminate on success only when asked to."""
    env = ReachTask(scara3, target=[0.3325683, 0.0657366, 0.3746], config={"max_steps": 3})
    env.reset(seed=0)
    flags = [env.step(np.zeros(3))[3] for _ in range(3)]
    assert flags == [False, False, True]
    done = ReachTask(
        scara3, target="random", config={"terminate_on_success": True, "success_threshold": 10.0}
    )
    done.reset(seed=0)
    assert done.step(np.zeros(3))[2] is True


def test_perturbation_changes_dynamics_reproducibly(scara4: Assembly) -> None:
    """A perturbed task differs from the nominal one, and equally for the same seed."""
    actions = np.full((20, 4), 0.7)

    def run(perturbation):
        env = ReachTask(scara4, target=O_4DOF, perturbation=perturbation)
        obs, _ = env.reset(seed=5)
        for a in actions:
            obs = env.step(a)[0]
        return obs

    p = Perturbation(obs_noise=0.0, action_latency=2)
    assert not np.allclose(run(None), run(p))
    np.testing.assert_array_equal(run(p), run(p))
    noisy = Perturbation(
        kp_scale=(1, 1), damping_scale=(1, 1), mass_scale=(1, 1), obs_noise=1e-3, action_latency=0
    )
    assert np.abs(run(noisy) - run(None)).max() > 1e-4


def test_gymnasium_registration() -> None:
    """gymnasium.make builds the task from a spec path."""
    env = gym.make(ml.ENV_ID, spec=str(EXAMPLES / "scara_3dof.yaml"), target="random")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (15,)
    env.close()


def test_bad_settings_are_clear_errors(scara3: Assembly) -> None:
    """Unknown settings and bad values name the setting."""
    with pytest.raises(LearningError, match="did you mean 'max_steps'"):
        ReachTask(scara3, config={"max_step": 10})
    with pytest.raises(LearningError, match="action_mode"):
        ReachTask(scara3, config={"action_mode": "torque"})
    with pytest.raises(LearningError, match="target"):
        ReachTask(scara3, target=[1, 2])


def test_targets_around_home_stay_near_home(scara4: Assembly) -> None:
    """{random_around_home: r} draws targets from joint values within r of the home pose."""
    env = ReachTask(scara4, target={"random_around_home": 0.1})
    home_ee = scara4.kinematics().position(scara4.home)
    for seed in range(5):
        _, info = env.reset(seed=seed)
        # 0.1 rad on 4 joints moves a 0.92 m arm by at most about 0.25 m
        assert np.linalg.norm(info["target"] - home_ee) < 0.25
    with pytest.raises(LearningError, match="random_around_home"):
        ReachTask(scara4, target={"random_around_home": -1})


def test_joint_features_are_the_jacobian_and_the_error_gradient(scara4: Assembly) -> None:
    """With ``joint_features``, each joint's slice holds Pinocchio's Jacobian column of the
    end effector, that column dotted with the end-effector error, the servo error and the
    damped least-squares step onto the target."""
    env = ReachTask(scara4, target=O_4DOF, config={"joint_features": True})
    lay = env.layout
    assert lay["jacobian"].size == 3 * env.dof and lay["error_gradient"].size == env.dof
    assert lay["jacobian"].labels[3] == f"jacobian[{scara4.joint_names[1]}][x]"
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        q = obs[lay["q"].slice].astype(float)
        jac = scara4.kinematics().jacobian(q)[:3]
        columns = obs[lay["jacobian"].slice].reshape(env.dof, 3).T
        np.testing.assert_allclose(columns, jac, atol=1e-6)
        gradient = obs[lay["ee_error"].slice] @ columns
        np.testing.assert_allclose(obs[lay["error_gradient"].slice], gradient, atol=1e-6)
        servo = obs[lay["ctrl"].slice] - obs[lay["q"].slice]
        np.testing.assert_allclose(obs[lay["servo_error"].slice], servo, atol=1e-6)
        error = obs[lay["ee_error"].slice].astype(float)
        damped = jac[:3] @ jac[:3].T + 0.01**2 * np.eye(3)
        step = -jac[:3].T @ np.linalg.solve(damped, error)
        np.testing.assert_allclose(obs[lay["ik_step"].slice], step, rtol=1e-4, atol=1e-6)
    assert obs.shape == env.observation_space.shape and env.observation_space.contains(obs)
    plain = ReachTask(scara4, target=O_4DOF)
    assert "jacobian" not in plain.layout and plain.layout.size == lay.size - 6 * env.dof


@pytest.mark.parametrize("dof", [2, 6])
def test_following_the_ik_step_reaches_random_targets(dof: int) -> None:
    """Setting each servo to the joint position plus its ``ik_step`` (the damped
    least-squares step) brings arms of any joint count onto random reachable targets."""
    modules = ["scara_base", *["scara_joint"] * dof, "scara_ee"]
    env = ReachTask(
        Assembly.from_modules(modules),
        target={"random_around_home": 0.5},
        config={"joint_features": True, "action_mode": "delta", "init_range": 0.5},
    )
    lay = env.layout
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        start = float(np.linalg.norm(obs[lay["ee_error"].slice]))
        for _ in range(env.config.max_steps):
            wanted = obs[lay["ik_step"].slice] - obs[lay["servo_error"].slice]
            obs, _, _, _, info = env.step(np.clip(wanted / env.config.max_delta, -1, 1))
        assert start > 0.01 and info["distance"] < 1e-3


def test_episodes_start_within_half_a_radian_of_home_by_default(scara4) -> None:
    """gym.make with only a spec and a target starts within init_range 0.5 of home, as the
    task sets do; init_range null spreads the starts over the joint range."""
    import gymnasium as gym

    env = gym.make("modrobot/Reach-v0", spec=scara4, target=O_4DOF)
    home = np.asarray(scara4.home)
    starts = []
    for seed in range(20):
        env.reset(seed=seed)
        starts.append(env.unwrapped.data.qpos[: len(home)].copy())
    assert np.max(np.abs(np.array(starts) - home)) <= 0.5 + 1e-9
    wide = ReachTask(scara4, target=O_4DOF, config={"init_range": None})
    spread = []
    for seed in range(20):
        wide.reset(seed=seed)
        spread.append(wide.data.qpos[: len(home)].copy())
    assert np.max(np.abs(np.array(spread) - home)) > 0.5


def _same_episodes(one: ReachTask, other: ReachTask, seed: int, actions: np.ndarray) -> None:
    """The two tasks' episodes from ``reset(seed=seed)`` under ``actions`` are the same to
    the bit: observations, rewards, end effector positions and joint velocities."""
    runs = []
    for env in (one, other):
        obs, info = env.reset(seed=seed)
        steps = [obs, info["ee_position"]]
        for a in actions:
            obs, reward, _, _, info = env.step(a)
            steps += [obs, np.array(reward), info["ee_position"], env.data.qvel.copy()]
        runs.append(steps)
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


def test_a_twin_steps_as_a_task_built_anew_and_leaves_its_original_alone(
    scara4: Assembly,
) -> None:
    """A twin (the model shared) gives the episode of a task built from the same
    arguments, to the bit, while the original keeps its own state; a perturbed task has
    no twin."""
    cfg = ReachConfig(joint_features=True)
    original = ReachTask(scara4, target="random", config=cfg)
    original.reset(seed=3)
    before = original.data.qpos.copy()
    twin, fresh = original.twin(), ReachTask(scara4, target="random", config=cfg)
    assert twin.model is original.model and twin.data is not original.data
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 4))
    _same_episodes(twin, fresh, 7, actions)
    assert np.array_equal(original.data.qpos, before)
    with pytest.raises(LearningError, match="perturbed"):
        ReachTask(scara4, perturbation=Perturbation(obs_noise=0.01)).twin()


def test_a_task_that_never_renders_simulates_its_scene_without_the_sky(
    scara4: Assembly,
) -> None:
    """Without a render mode the scene is compiled without the skybox's texture (only
    seen in images; most of the compile): the same simulation to the bit as the scene
    ``rgb_array`` tasks render, sky included."""
    import mujoco

    sky = mujoco.mjtTexture.mjTEXTURE_SKYBOX
    plain = ReachTask(scara4, target=O_4DOF)
    shown = ReachTask(scara4, target=O_4DOF, render_mode="rgb_array")
    assert sky not in plain.model.tex_type.tolist()
    assert sky in shown.model.tex_type.tolist()
    assert plain.model.ntex == shown.model.ntex - 1
    actions = np.random.default_rng(1).uniform(-1, 1, (30, 4))
    _same_episodes(plain, shown, 5, actions)


def test_the_reach_of_the_bounds_is_worked_out_once_per_robot(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Tasks of one robot built from different Assembly objects (a task set's entries)
    share its reach estimate, by content key: worked out once, and the bounds it gives
    are those worked out anew (the memo off)."""
    from modrobot.kinematics import workspace
    from modrobot.learning.envs import reach as reach_mod

    real = workspace.estimate_reach
    calls: list[object] = []

    def counted(kin: object, *args: object, **kwargs: object) -> float:
        calls.append(kin)
        return real(kin, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(workspace, "estimate_reach", counted)
    reach_mod._REACH.clear()
    spec = EXAMPLES / "scara_4dof.yaml"
    first, second = ReachTask(spec), ReachTask(spec)
    assert first.assembly is not second.assembly
    assert first.kinematics is not second.kinematics
    assert calls == [first.kinematics]
    monkeypatch.setenv("MODROBOT_NO_CACHE", "1")
    anew = ReachTask(spec)
    assert calls == [first.kinematics, anew.kinematics]
    for task in (second, anew):
        for mine, theirs in zip(task.bounds, first.bounds, strict=True):
            assert np.array_equal(mine, theirs)
