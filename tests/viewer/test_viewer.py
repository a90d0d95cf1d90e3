"""The browser viewer's server side: what it draws, its sliders, the target inverse
kinematics follows, the workspace cloud, the readout, its address checks."""

from __future__ import annotations

import signal
import socket
import threading
import time
import urllib.request

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.errors import ConfigurationError, ViewerError
from modrobot.viewer import Viewer
from tests.conftest import EXAMPLES
from tests.viewer.oracle import pinocchio_pose, pinocchio_position


@pytest.fixture(scope="module")
def asm() -> Assembly:
    return Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml")


@pytest.fixture(scope="module")
def viewer(asm: Assembly):
    v = Viewer(asm, port=0)
    yield v
    v.stop()


def test_it_serves_its_page_on_this_machine_only(viewer: Viewer) -> None:
    """The address is 127.0.0.1 and the bound port; the page (viser's own client) loads."""
    assert viewer.url == f"http://127.0.0.1:{viewer.server.get_port()}"
    assert viewer.server.get_port() > 0
    with urllib.request.urlopen(viewer.url, timeout=10) as response:
        assert response.status == 200
        assert b"<html" in response.read(4096).lower()


def test_one_slider_per_joint_over_its_limits(viewer: Viewer, asm: Assembly) -> None:
    """Sliders are labelled with the joints' names, span their limits and start at home."""
    assert [s.label for s in viewer.sliders] == list(asm.joint_names)
    limits = asm.limits
    for slider, (low, high), home in zip(viewer.sliders, limits, asm.home, strict=True):
        assert (slider.min, slider.max) == (pytest.approx(low), pytest.approx(high))
        assert slider.value == pytest.approx(home)


def test_the_robot_is_drawn_with_its_modules_colours(viewer: Viewer, asm: Assembly) -> None:
    """Every visual of the URDF is a mesh of the scene, in its material's colour."""
    drawn = viewer.robot.urdf.scene.geometry
    assert set(asm.urdf.colors) <= set(drawn)
    for name, rgba in asm.urdf.colors.items():
        colour = drawn[name].visual.face_colors[0] / 255
        assert colour == pytest.approx(rgba, abs=1 / 255)


def test_a_slider_moves_its_joint_only_and_the_drawing(viewer: Viewer, asm: Assembly) -> None:
    """A slider's new value (as the page sends it) changes that joint alone, the drawn
    frames and the readout, which shows the end effector's position by Pinocchio."""
    viewer.set_q(asm.home)
    before = viewer.robot.drawn_pose(asm.ee_frame)
    viewer.sliders[2].value = 0.7
    expected = asm.home.copy()
    expected[2] = 0.7
    assert viewer.q == pytest.approx(expected)
    assert not np.allclose(viewer.robot.drawn_pose(asm.ee_frame), before)
    x, y, z = pinocchio_position(asm, expected)
    assert f"{x:.4f}, {y:.4f}, {z:.4f}" in viewer.readout.content


@pytest.mark.parametrize("example", ["arm_6dof.yaml", "hebi/t_series_7dof.yaml"])
def test_the_drawn_pose_is_pinocchios(example: str) -> None:
    """At random configurations the end-effector link is drawn where Pinocchio puts it
    (the scene's frames composed from the root), to 1e-9."""
    asm = Assembly.from_yaml(EXAMPLES / example)
    v = Viewer(asm, port=0)
    try:
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = v.kin.random_configuration(rng)
            v.set_q(q)
            drawn = v.robot.drawn_pose(asm.ee_frame)
            assert drawn == pytest.approx(pinocchio_pose(asm, q), abs=1e-9)
    finally:
        v.stop()


def test_set_q_moves_the_sliders_and_checks_its_size(viewer: Viewer, asm: Assembly) -> None:
    """set_q moves every slider to the values; a wrong size is a ConfigurationError."""
    q = np.linspace(-0.5, 0.5, asm.dof)
    viewer.set_q(q)
    assert [s.value for s in viewer.sliders] == pytest.approx(q)
    with pytest.raises(ConfigurationError, match=f"expected {asm.dof} values"):
        viewer.set_q([0.0])


def test_the_target_is_followed_by_inverse_kinematics(viewer: Viewer, asm: Assembly) -> None:
    """Moving the target solves inverse kinematics from the pose drawn: the drawn pose
    puts the end effector on the target to 1e-4 m (Pinocchio); the page's target fields
    and status follow."""
    viewer.set_q(asm.home)
    goal = pinocchio_position(asm, np.full(asm.dof, 0.3))
    result = viewer.move_target(goal)
    assert result is not None and result.success
    assert np.linalg.norm(pinocchio_position(asm, viewer.q) - goal) < 1e-4
    assert viewer.target == pytest.approx(goal)
    assert viewer.target_input.value == pytest.approx(goal, abs=1e-6)
    assert viewer.ik_status.content.startswith("IK: reached")


def test_a_target_out_of_reach_gives_the_closest_point(viewer: Viewer, asm: Assembly) -> None:
    """A target far away is not reached: the robot is drawn at the closest point found and
    the status says the target is out of reach."""
    result = viewer.move_target([5.0, 0.0, 0.5])
    assert result is not None and not result.success
    assert viewer.q == pytest.approx(result.q)
    assert "out of reach" in viewer.ik_status.content


def test_without_following_the_target_moves_alone(viewer: Viewer, asm: Assembly) -> None:
    """With the page's 'Follow with IK' off, moving the target leaves the robot."""
    viewer.set_q(asm.home)
    viewer.follow.value = False
    try:
        assert viewer.move_target([0.3, 0.1, 0.4]) is None
        assert viewer.q == pytest.approx(asm.home)
        assert viewer.target == pytest.approx([0.3, 0.1, 0.4])
    finally:
        viewer.follow.value = True


def test_the_workspace_cloud_is_drawn_on_demand(viewer: Viewer, asm: Assembly) -> None:
    """The cloud appears only when asked, holds the samples (within the arm's reach of the
    base), and the checkbox hides it."""
    assert viewer.cloud is None or not viewer.cloud.visible
    count = viewer.show_workspace(400)
    assert count == 400 and viewer.cloud is not None and viewer.cloud.visible
    points = np.asarray(viewer.cloud.points, dtype=float)
    assert points.shape == (400, 3)
    reach = np.linalg.norm(pinocchio_position(asm, asm.home)) + 0.5
    assert np.linalg.norm(points, axis=1).max() < reach
    viewer.workspace_toggle.value = False
    assert not viewer.cloud.visible


def test_a_new_cloud_is_seen_only_with_its_checkbox_on(asm: Assembly) -> None:
    """The cloud is published last (another thread, the page's or a test's, that sees it
    sees the checkbox on already): every value ``cloud`` takes after the first sampling
    finds the checkbox on."""
    seen: list[bool] = []

    class Watched(Viewer):
        def __setattr__(self, name: str, value: object) -> None:
            if name == "cloud" and value is not None:
                seen.append(bool(self.workspace_toggle.value))
            super().__setattr__(name, value)

    v = Watched(asm, port=0)
    try:
        v.show_workspace(50)
        v.workspace_toggle.value = False
        v.show_workspace(50)
    finally:
        v.stop()
    assert seen == [True, True]


def test_playing_without_a_run_says_how_to_give_one(viewer: Viewer) -> None:
    """play() without a run is a ViewerError naming --run."""
    with pytest.raises(ViewerError, match="--run RUN_DIR"):
        viewer.play()


def test_a_port_in_use_is_refused_naming_it(asm: Assembly) -> None:
    """A port something listens on is a ViewerError naming host and port (viser would
    move to the next port silently)."""
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewerError, match=f"--host 127.0.0.1 --port {port}: .*in use"):
            Viewer(asm, port=port)


@pytest.mark.parametrize(
    ("host", "port", "message"),
    [
        ("127.0.0.1", 70000, "expected a port from 0 to 65535, got 70000"),
        ("192.0.2.1", 0, "--host 192.0.2.1 --port 0: cannot listen there"),
        ("no.such.host.invalid", 0, "--host no.such.host.invalid: not an address"),
    ],
)
def test_an_address_that_cannot_be_bound_is_refused(
    asm: Assembly, host: str, port: int, message: str
) -> None:
    """A port out of range, an address of another machine or an unknown name is a
    ViewerError (viser would wait forever on an address it cannot bind)."""
    with pytest.raises(ViewerError, match=message):
        Viewer(asm, host=host, port=port)


def test_it_starts_at_given_joint_values_the_target_on_the_end_effector(asm: Assembly) -> None:
    """Viewer(q=...) draws q, the sliders at it, the target where the end effector is."""
    q = np.full(asm.dof, 0.2)
    v = Viewer(asm, port=0, q=q)
    try:
        assert v.q == pytest.approx(q)
        assert [s.value for s in v.sliders] == pytest.approx(q)
        assert v.target == pytest.approx(pinocchio_position(asm, q), abs=1e-9)
        assert "to the target: 0.000 mm" in v.readout.content
    finally:
        v.stop()


def test_a_page_value_out_of_range_or_not_finite_is_not_drawn(viewer: Viewer) -> None:
    """A slider sent past its limit draws the joint at the limit; a slider or target field
    sent NaN or infinity (a page can send any number) changes nothing, and the inputs go
    back to what is drawn."""
    from modrobot.viewer.viewer import _set

    viewer.set_q(viewer.asm.home)
    viewer.move_target(viewer.ee_pose()[:3, 3], solve=False)
    slider = viewer.sliders[0]
    _set(slider, slider.max + 100.0)
    assert viewer.q[0] == pytest.approx(slider.max) and slider.value == pytest.approx(slider.max)
    before, target = viewer.q, viewer.target
    for bad in (float("nan"), float("inf")):
        _set(slider, bad)
        assert np.array_equal(viewer.q, before) and slider.value == pytest.approx(before[0])
        _set(viewer.target_input, (bad, 0.0, 0.3))
        assert np.array_equal(viewer.target, target) and np.array_equal(viewer.q, before)
        assert np.allclose(viewer.target_input.value, target, atol=1e-6)


def test_wait_stops_on_a_ctrl_c_another_thread_receives(viewer: Viewer) -> None:
    """A SIGINT the kernel hands to another thread of the process (the server's, say) sets
    Python's flag without waking the main thread's sleep: wait() still raises
    KeyboardInterrupt at once (here within 2 s; a guard interrupts the main thread
    itself after 10 s, which a long sleep would wait for)."""
    main = threading.get_ident()

    def other_thread() -> None:
        time.sleep(0.3)
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)

    guard = threading.Timer(10.0, signal.pthread_kill, (main, signal.SIGINT))
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)  # not ignored
    threading.Thread(target=other_thread, daemon=True).start()
    guard.start()
    start = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            viewer.wait()
    finally:
        guard.cancel()
        signal.signal(signal.SIGINT, inherited)
    assert time.perf_counter() - start < 2.0
