"""ROS 2 description packages (export_ros2, `modrobot export-ros2`), checked without ROS:
the xacro expands with the xacro package to the robot's URDF (same FK in yourdfpy and
Pinocchio), ros2_control names the moving joints with their limits, the SRDF's disabled
pairs hold on fresh collision queries, package.xml validates against the format 3 schema,
the launch files compile and name files of the package, every package:// path resolves."""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from lxml import etree as ET

from modrobot import Assembly, Catalog, Spec
from modrobot.assembly.outputs.ros2 import Ros2Package, export_ros2
from modrobot.assembly.outputs.ros2.export import expand
from modrobot.assembly.outputs.ros2.launch import EXEC_DEPENDS
from tests.hostile.folders import MESH_MODULE

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = ROOT / "tests" / "data" / "ros2" / "package_format3.xsd"
MOVABLE = ("revolute", "continuous", "prismatic")
EXPORT_SAMPLES = 1000  # the Setup Assistant's 10,000 take ~5 s on Daisy; 1,000 prove the rule
CHECK_SAMPLES = 2000

DUAL_ARM = Path(__file__).resolve().parents[1] / "data" / "dual_arm.yaml"
"""A tree: a torso on a waist carrying two arms, a gripper on the right one."""

MESH_XACRO = """<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
<xacro:macro name="meshlink" params="">
  <link name="body">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual><origin xyz="0 0 0.1"/><geometry><mesh filename="meshes/body.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><mesh filename="meshes/body.stl"/></geometry>
    </collision>
  </link>
</xacro:macro>
</robot>
"""


@dataclass(frozen=True)
class Exported:
    """A robot and the package written from it."""

    asm: Assembly
    package: Ros2Package

    @property
    def dir(self) -> Path:
        return self.package.out_dir

    def file(self, rel: str) -> Path:
        return self.dir / rel

    def expanded(self, **arguments: str) -> str:
        return expand(self.dir / "urdf" / f"{self.package.name}.urdf.xacro", **arguments)


def _mesh_robot(root: Path) -> Assembly:
    import trimesh

    folder = root / "meshlink"
    (folder / "meshes").mkdir(parents=True)
    trimesh.creation.box((0.06, 0.06, 0.2)).export(str(folder / "meshes" / "body.stl"))
    (folder / "module.yaml").write_text(MESH_MODULE)
    (folder / "meshlink.urdf.xacro").write_text(MESH_XACRO)
    return Assembly.from_modules(
        ["fixed_base", "revolute", "meshlink", {"module": "revolute", "axis": [1, 0, 0]},
         "meshlink", "tool_flange"],
        catalog=Catalog([root]),
        name="meshy",
    )  # fmt: skip


def _robot(name: str, tmp: Path) -> Assembly:
    if name == "dual_arm":
        return Assembly.from_yaml(DUAL_ARM)
    if name == "meshy":
        return _mesh_robot(tmp / "catalog")
    return Assembly.from_yaml(ROOT / "examples" / "hebi" / f"{name}.yaml")


ROBOTS = ("a2085_06", "dual_arm", "daisy", "meshy")


@pytest.fixture(scope="module", params=ROBOTS)
def exported(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Exported:
    tmp = tmp_path_factory.mktemp(request.param)
    asm = _robot(request.param, tmp)
    return Exported(asm, export_ros2(asm, tmp / asm.name, samples=EXPORT_SAMPLES))


def _links_and_joints(urdf: str) -> tuple[list[str], dict[str, ET._Element]]:
    root = ET.fromstring(urdf.encode())
    return [str(el.get("name")) for el in root.findall("link")], {
        str(el.get("name")): el for el in root.findall("joint")
    }


def _resolver(ex: Exported) -> dict[str, str]:
    """package_dirs for Pinocchio: the folder that holds the package (named after it)."""
    assert ex.dir.name == ex.package.name
    return {"package_dirs": str(ex.dir.parent)}


# --------------------------------------------------------------------------- description
def test_the_xacro_expands_to_the_robots_urdf_with_the_same_fk(exported: Exported) -> None:
    """The expanded xacro has robot.urdf's links and joints, and Pinocchio (from it, meshes
    from the package) and yourdfpy (from it) place every link where robot.urdf's Pinocchio
    model does, at random configurations (1e-9 m)."""
    import yourdfpy

    asm, urdf = exported.asm, exported.expanded()
    links, joints = _links_and_joints(urdf)
    ref_links, ref_joints = _links_and_joints(asm.to_urdf())
    assert links == ref_links and list(joints) == list(ref_joints)
    model = pin.buildModelFromXML(urdf)
    pin.buildGeomFromUrdfString(
        model, urdf, pin.GeometryType.COLLISION, package_dirs=[str(exported.dir.parent)]
    )
    data = model.createData()
    prefix = f"package://{exported.package.name}/"
    robot = yourdfpy.URDF(
        yourdfpy.URDF._parse_robot(ET.fromstring(urdf.encode())),
        filename_handler=lambda fname: str(exported.dir / fname.removeprefix(prefix)),
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )
    kin = asm.kinematics()
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = kin.random_configuration(rng)
        robot.update_cfg(dict(zip(asm.joint_names, q, strict=True)))
        pin.framesForwardKinematics(model, data, kin.to_pinocchio(q))
        for link in links:
            want = kin.fk(q, link)
            got = data.oMf[model.getFrameId(link)].homogeneous
            np.testing.assert_allclose(got, want, atol=1e-9)
            np.testing.assert_allclose(robot.get_transform(link, links[0]), want, atol=1e-9)


def test_the_prefix_argument_goes_before_every_name(exported: Exported) -> None:
    """`prefix:=left_` renames every link, joint and ros2_control joint, nothing else."""
    plain = exported.expanded()
    left = exported.expanded(prefix="left_")
    links, joints = _links_and_joints(left)
    assert links == ["left_" + n for n in _links_and_joints(plain)[0]]
    assert list(joints) == ["left_" + n for n in _links_and_joints(plain)[1]]
    control = ET.fromstring(left.encode()).find("ros2_control")
    assert [j.get("name") for j in control.findall("joint")] == [
        "left_" + n for n in exported.asm.joint_names
    ]


def test_ros2_control_names_the_moving_joints_with_their_limits(exported: Exported) -> None:
    """One ros2_control system: mock_components/GenericSystem by default, the plugin given
    with use_mock_hardware:=false; each moving joint of the URDF exactly once, a position
    command bounded by its URDF limits (unbounded when continuous), position (starting at
    home) and velocity states."""
    asm = exported.asm
    urdf = exported.expanded()
    root = ET.fromstring(urdf.encode())
    (control,) = root.findall("ros2_control")
    assert control.get("type") == "system"
    assert control.findtext("hardware/plugin") == "mock_components/GenericSystem"
    real = ET.fromstring(
        exported.expanded(use_mock_hardware="false", hardware_plugin="my_hw/MyArm").encode()
    )
    assert real.findtext("ros2_control/hardware/plugin") == "my_hw/MyArm"
    _, joints = _links_and_joints(urdf)
    moving = {n: el for n, el in joints.items() if el.get("type") in MOVABLE}
    named = [j.get("name") for j in control.findall("joint")]
    assert sorted(named) == sorted(moving) and len(named) == len(set(named))
    home = dict(zip(asm.joint_names, asm.home, strict=True))
    for joint in control.findall("joint"):
        name = joint.get("name")
        limit = moving[name].find("limit")
        (command,) = joint.findall("command_interface")
        assert command.get("name") == "position"
        params = {p.get("name"): float(p.text) for p in command.findall("param")}
        if moving[name].get("type") == "continuous":
            assert params == {}
        else:
            assert params == {"min": float(limit.get("lower")), "max": float(limit.get("upper"))}
        states = [s.get("name") for s in joint.findall("state_interface")]
        assert states == ["position", "velocity"]
        initial = joint.find("state_interface/param[@name='initial_value']")
        assert float(initial.text) == pytest.approx(home[name], abs=1e-15)


def test_the_controllers_drive_every_moving_joint_once(exported: Exported) -> None:
    """ros2_controllers.yaml: the joint state broadcaster and trajectory controllers that
    share no joint and together drive every moving joint; moveit_controllers.yaml names
    the same controllers with the same joints."""
    doc = yaml.safe_load(exported.file("config/ros2_controllers.yaml").read_text())
    manager = doc["controller_manager"]["ros__parameters"]
    assert manager["joint_state_broadcaster"]["type"] == (
        "joint_state_broadcaster/JointStateBroadcaster"
    )
    trajectory = [
        k for k, v in manager.items() if isinstance(v, dict) and "Trajectory" in v["type"]
    ]
    assert "arm_controller" in trajectory
    driven = [j for c in trajectory for j in doc[c]["ros__parameters"]["joints"]]
    assert sorted(driven) == sorted(exported.asm.joint_names)
    for c in trajectory:
        assert doc[c]["ros__parameters"]["command_interfaces"] == ["position"]
    moveit = yaml.safe_load(exported.file("config/moveit_controllers.yaml").read_text())
    simple = moveit["moveit_simple_controller_manager"]
    assert simple["controller_names"] == trajectory
    for c in trajectory:
        assert simple[c]["joints"] == doc[c]["ros__parameters"]["joints"]


# --------------------------------------------------------------------------- MoveIt
def test_kinematics_gives_each_arm_kdl_position_only_below_6_joints(exported: Exported) -> None:
    """kinematics.yaml: KDL for each arm of the SRDF; an arm of fewer than 6 joints cannot
    reach most orientations, so KDL solves its position only (``position_only_ik``), as
    MoveIt's interactive marker and pose goals need."""
    doc = yaml.safe_load(exported.file("config/kinematics.yaml").read_text())
    arms = {arm.name: arm for arm in exported.package.groups.arms}
    assert sorted(doc) == sorted(arms)
    for name, entry in doc.items():
        assert entry["kinematics_solver"] == "kdl_kinematics_plugin/KDLKinematicsPlugin"
        assert entry["kinematics_solver_timeout"] > 0
        assert entry.get("position_only_ik", False) is (len(arms[name].joints) < 6)


def test_joint_limits_let_every_moveit_2_time_a_plan(exported: Exported) -> None:
    """joint_limits.yaml: each moving joint once, with the URDF's position limits (none when
    continuous) and velocity limit, and an acceleration limit (MoveIt 2 on Jazzy refuses
    to time a plan without one): every value a double,
    as MoveIt's parameters are declared."""
    from modrobot.assembly.outputs.ros2.moveit import ACCELERATION_TIME

    doc = yaml.safe_load(exported.file("config/joint_limits.yaml").read_text())
    assert 0 < doc["default_velocity_scaling_factor"] <= 1
    assert 0 < doc["default_acceleration_scaling_factor"] <= 1
    _, joints = _links_and_joints(exported.expanded())
    moving = {n: el for n, el in joints.items() if el.get("type") in MOVABLE}
    limits = doc["joint_limits"]
    assert sorted(limits) == sorted(moving)
    for name, entry in limits.items():
        urdf = moving[name].find("limit")
        bounded = moving[name].get("type") != "continuous"
        assert entry["has_position_limits"] is bounded
        if bounded:
            assert entry["min_position"] == float(urdf.get("lower"))
            assert entry["max_position"] == float(urdf.get("upper"))
        assert entry["has_velocity_limits"] is True
        assert entry["max_velocity"] == float(urdf.get("velocity")) > 0
        assert entry["has_acceleration_limits"] is True
        assert entry["max_acceleration"] == pytest.approx(
            entry["max_velocity"] / ACCELERATION_TIME, rel=1e-12
        )
        floats = [v for k, v in entry.items() if not k.startswith("has_")]
        assert all(isinstance(v, float) for v in floats), entry


def _srdf(ex: Exported) -> ET._Element:
    return ET.parse(str(ex.file(f"config/{ex.package.name}.srdf"))).getroot()


def test_the_srdf_has_a_chain_per_branch_and_its_end_effector(exported: Exported) -> None:
    """Each arm is a chain from the root to a link of the URDF whose path holds its joints;
    every end-effector frame is in an end effector's group, mounted on its arm's tip; the
    `home` states are the home configuration; the virtual joint fixes the root to world;
    kinematics.yaml has a solver per arm; the robot name is the URDF's."""
    asm = exported.asm
    srdf = _srdf(exported)
    urdf = asm.to_urdf()
    links, joints = _links_and_joints(urdf)
    assert srdf.get("name") == ET.fromstring(urdf.encode()).get("name")
    chains = {
        g.get("name"): g.find("chain") for g in srdf.findall("group") if g.find("chain") is not None
    }
    parent = {j.find("child").get("link"): j for j in joints.values()}
    for chain in chains.values():
        assert chain.get("base_link") == links[0] and chain.get("tip_link") in links
    ees = srdf.findall("end_effector")
    groups = {g.get("name"): g for g in srdf.findall("group")}
    in_ees = {link.get("name") for e in ees for link in groups[e.get("group")].findall("link")}
    assert set(asm.ee_frames) <= in_ees
    for ee in ees:
        if ee.get("parent_group") is not None:
            assert chains[ee.get("parent_group")].get("tip_link") == ee.get("parent_link")
    home = dict(zip(asm.joint_names, asm.home, strict=True))
    for state in srdf.findall("group_state"):
        assert state.get("name") == "home" and state.get("group") in groups
        for j in state.findall("joint"):
            assert float(j.get("value")) == pytest.approx(home[j.get("name")], abs=1e-15)
    (virtual,) = srdf.findall("virtual_joint")
    assert (virtual.get("parent_frame"), virtual.get("child_link")) == ("world", links[0])
    kinematics = yaml.safe_load(exported.file("config/kinematics.yaml").read_text()) or {}
    assert set(kinematics) == set(chains)
    for name, chain in chains.items():  # the chain's joints: the moving ones on its path
        link, path = chain.get("tip_link"), []
        while link in parent:
            path.append(parent[link].get("name"))
            link = parent[link].find("parent").get("link")
        grouped = next(a for a in exported.package.groups.arms if a.name == name).joints
        assert list(grouped) == [j for j in path[::-1] if joints[j].get("type") in MOVABLE]


def test_the_groups_of_an_arm_and_of_a_tree(tmp_path: Path) -> None:
    """The HEBI arm kit is one arm of its six joints with its end effector; the dual arm
    is one arm per branch (the waist in both) and the gripper's fingers are the right
    hand's end-effector joints, with a controller of their own."""
    arm = Assembly.from_yaml(ROOT / "examples" / "hebi" / "a2085_06.yaml")
    groups = export_ros2(arm, tmp_path / "a2085_06", samples=50).groups
    assert [(a.name, a.joints) for a in groups.arms] == [("arm", arm.joint_names)]
    assert [(e.name, e.parent_group) for e in groups.end_effectors] == [("ee1", "arm")]
    dual = Assembly.from_yaml(DUAL_ARM)
    out = tmp_path / "dual_arm"
    groups = export_ros2(dual, out, samples=50).groups
    assert [(a.name, a.joints) for a in groups.arms] == [
        ("l_hand_arm", ("waist_joint", "l_shoulder_joint", "l_elbow_joint")),
        ("r_hand_arm", ("waist_joint", "r_shoulder_joint", "r_elbow_joint")),
    ]
    hands = {e.name: e.joints for e in groups.end_effectors}
    assert hands == {"l_hand": (), "r_hand": ("r_grip_left", "r_grip_right")}
    controllers = yaml.safe_load((out / "config" / "ros2_controllers.yaml").read_text())
    assert controllers["r_hand_controller"]["ros__parameters"]["joints"] == [
        "r_grip_left",
        "r_grip_right",
    ]


def _geometry(
    ex: Exported,
) -> tuple[pin.Model, pin.GeometryModel, list[str], list[tuple[str, str]]]:
    """Pinocchio's model and collision geometry of the expanded package URDF, with a
    collision pair for every two geometries of different links; the link of each pair."""
    urdf = ex.expanded()
    model = pin.buildModelFromXML(urdf)
    geom = pin.buildGeomFromUrdfString(
        model, urdf, pin.GeometryType.COLLISION, package_dirs=[str(ex.dir.parent)]
    )
    owner = [model.frames[g.parentFrame].name for g in geom.geometryObjects]
    pairs = []
    for i in range(len(owner)):
        for j in range(i + 1, len(owner)):
            if owner[i] != owner[j]:
                geom.addCollisionPair(pin.CollisionPair(i, j))
                pairs.append(tuple(sorted((owner[i], owner[j]))))
    return model, geom, owner, pairs


def _in_collision(model: pin.Model, geom: pin.GeometryModel, pairs: list, q: np.ndarray) -> set:
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.computeCollisions(model, data, geom, gdata, q, False)
    return {pairs[k] for k, r in enumerate(gdata.collisionResults) if r.isCollision()}


def test_disabled_pairs_hold_on_fresh_collision_queries(exported: Exported) -> None:
    """Against coal's collision queries on the package's own URDF and meshes: a pair
    disabled as never in collision is in collision in none of 2,000 fresh random
    configurations; every pair in collision at home is disabled; an adjacent pair is two
    links joined by a joint, or through links without collision geometry; each pair is
    disabled once, between links with geometry."""
    asm = exported.asm
    kin = asm.kinematics()
    model, geom, owner, pairs = _geometry(exported)
    disabled = {
        tuple(sorted((d.get("link1"), d.get("link2")))): d.get("reason")
        for d in _srdf(exported).findall("disable_collisions")
    }
    assert len(disabled) == len(_srdf(exported).findall("disable_collisions"))
    assert {link for pair in disabled for link in pair} <= set(owner)
    never = {p for p, r in disabled.items() if r == "Never"}
    rng = np.random.default_rng(12345)  # not the export's seed
    hits: set = set()
    for _ in range(CHECK_SAMPLES):
        hits |= _in_collision(model, geom, pairs, kin.to_pinocchio(kin.random_configuration(rng)))
    assert not hits & never, sorted(hits & never)[:5]
    assert _in_collision(model, geom, pairs, kin.to_pinocchio(asm.home)) <= set(disabled)
    _, joints = _links_and_joints(asm.to_urdf())
    with_geometry = set(owner)
    graph: dict[str, set[str]] = {}
    for j in joints.values():
        a, b = j.find("parent").get("link"), j.find("child").get("link")
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set()).add(a)
    for (a, b), reason in disabled.items():
        if reason != "Adjacent":
            continue
        seen, todo = {a}, [a]  # walk from a through links without geometry
        while todo:
            for n in graph[todo.pop()]:
                if n not in seen:
                    seen.add(n)
                    if n not in with_geometry:
                        todo.append(n)
        assert b in seen, (a, b)


def test_pairs_in_collision_everywhere_are_disabled(tmp_path: Path) -> None:
    """Short links and a joint housing overlap their neighbours: the pairs in collision in
    every one of 20 random configurations are disabled as adjacent, in collision at home,
    or always in collision, never left enabled."""
    spec = """name: overlap
modules:
  - {module: fixed_base}
  - {module: revolute, id: j1}
  - {module: link, id: a, length: 0.02}
  - {module: link, id: b, length: 0.02}
  - {module: link, id: c, length: 0.02}
  - {module: tool_flange}
"""
    asm = Assembly.from_spec(Spec.from_text(spec, "overlap.yaml"))
    result = export_ros2(asm, tmp_path / "overlap", samples=100)
    reasons = {(d.link1, d.link2): d.reason for d in result.disabled}
    model, geom, _, pairs = _geometry(Exported(asm, result))
    kin = asm.kinematics()
    always = set.intersection(
        *(_in_collision(model, geom, pairs, kin.to_pinocchio(kin.random_configuration(s)))
          for s in range(20))
    )  # fmt: skip
    assert always
    for pair in always:
        assert reasons.get(pair, reasons.get(pair[::-1])) in ("Adjacent", "Default", "Always")


# --------------------------------------------------------------------------- package
def test_package_xml_validates_against_the_format_3_schema(exported: Exported) -> None:
    """package.xml is valid against REP 149's XSD, names the package, builds with
    ament_cmake and depends on every package its launch files run."""
    schema = ET.XMLSchema(ET.parse(str(SCHEMA)))
    doc = ET.parse(str(exported.file("package.xml")))
    schema.assertValid(doc)
    assert doc.findtext("name") == exported.package.name
    assert doc.findtext("export/build_type") == "ament_cmake"
    depends = {e.text for e in doc.findall("exec_depend")}
    assert depends == set(EXEC_DEPENDS)


def _launch_calls(path: Path) -> tuple[list[list[str]], set[str]]:
    """The package files a launch file joins (PathJoinSubstitution of constants after the
    package share) and the packages of its nodes."""
    tree = ast.parse(path.read_text(), str(path))
    joins, packages = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id == "PathJoinSubstitution":
                (parts,) = node.args
                joins.append([p.value for p in parts.elts if isinstance(p, ast.Constant)])
            if node.func.id == "Node":
                kw = {k.arg: k.value for k in node.keywords}
                packages.add(kw["package"].value)
    return joins, packages


def _string_calls(path: Path, function: str) -> set[str]:
    """The string constants given to ``function(...)`` in a launch file."""
    return {
        arg.value
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == function
        for arg in node.args
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str)
    }


def test_launch_files_compile_and_name_files_of_the_package(exported: Exported) -> None:
    """view.launch.py and demo.launch.py compile, define generate_launch_description,
    name only files that exist in the package, run nodes of packages package.xml depends
    on, read only launch arguments they declare, pass the xacro only arguments it has;
    RViz shows the robot description in the root link's frame; demo starts exactly the
    controllers of ros2_controllers.yaml."""
    doc = ET.parse(str(exported.file("package.xml")))
    depends = {e.text for e in doc.findall("exec_depend")}
    xacro = ET.parse(str(exported.file(f"urdf/{exported.package.name}.urdf.xacro")))
    xacro_args = {
        el.get("name") for el in xacro.getroot().iter("{http://www.ros.org/wiki/xacro}arg")
    }
    for name in ("view", "demo"):
        path = exported.file(f"launch/{name}.launch.py")
        source = path.read_text()
        compile(source, str(path), "exec")
        assert "def generate_launch_description" in source
        assert f"PACKAGE = {exported.package.name!r}" in source
        joins, packages = _launch_calls(path)
        assert joins and packages <= depends
        for parts in joins:
            assert exported.file("/".join(parts)).is_file(), parts
        declared = _string_calls(path, "DeclareLaunchArgument")
        assert _string_calls(path, "LaunchConfiguration") <= declared
        passed = _string_calls(path, "robot_description")
        assert passed and passed <= xacro_args and passed <= declared
    rviz = yaml.safe_load(exported.file("config/view.rviz").read_text())["Visualization Manager"]
    root_link = _links_and_joints(exported.asm.to_urdf())[0][0]
    assert rviz["Global Options"]["Fixed Frame"] == root_link
    (model,) = [d for d in rviz["Displays"] if d["Class"] == "rviz_default_plugins/RobotModel"]
    assert model["Description Topic"]["Value"] == "/robot_description"
    demo = ast.parse(exported.file("launch/demo.launch.py").read_text())
    started = next(
        ast.literal_eval(n.value)
        for n in ast.walk(demo)
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "CONTROLLERS"
    )
    manager = yaml.safe_load(exported.file("config/ros2_controllers.yaml").read_text())
    listed = [k for k in manager["controller_manager"]["ros__parameters"] if k != "update_rate"]
    assert ["joint_state_broadcaster", *started] == listed


def test_view_launch_shows_rviz_in_the_root_link_frame_of_any_prefix(exported: Exported) -> None:
    """view.launch.py's RViz takes its fixed frame from the prefix argument and the root
    link (``-f <prefix><root>``: with prefix:=left_ the frame of view.rviz would not
    exist); joint states come from the sliders, or with gui:=false from
    joint_state_publisher (without any, the moving links have no frame)."""
    root_link = _links_and_joints(exported.asm.to_urdf())[0][0]
    view = ast.parse(exported.file("launch/view.launch.py").read_text())
    nodes = {}
    for n in ast.walk(view):
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node":
            keywords = {k.arg: k.value for k in n.keywords}
            nodes[ast.literal_eval(keywords.pop("executable"))] = keywords
    arguments = ast.unparse(nodes["rviz2"]["arguments"])
    assert arguments == f"['-d', rviz_config, '-f', [LaunchConfiguration('prefix'), {root_link!r}]]"
    gui = "LaunchConfiguration('gui')"
    assert ast.unparse(nodes["joint_state_publisher_gui"]["condition"]) == f"IfCondition({gui})"
    assert ast.unparse(nodes["joint_state_publisher"]["condition"]) == f"UnlessCondition({gui})"


def test_every_package_path_resolves_inside_the_package(exported: Exported) -> None:
    """Every package:// path of every file names this package and a file inside it; the
    meshes are copies of the modules' files; CMakeLists.txt installs every folder."""
    name = exported.package.name
    found = 0
    for path in exported.dir.rglob("*"):
        if path.suffix in (".stl", ".dae", ".obj") or not path.is_file():
            continue
        for uri in re.findall(r"package://[^\"'<>\s]+", path.read_text()):
            package, _, rest = uri.removeprefix("package://").partition("/")
            assert package == name
            target = (exported.dir / rest).resolve()
            assert target.is_file() and target.is_relative_to(exported.dir.resolve())
            found += 1
    expanded = re.findall(r'filename="([^"]+)"', exported.expanded())
    assert all(uri.startswith(f"package://{name}/meshes/") for uri in expanded)
    sources = {Path(m) for m in re.findall(r'filename="([^"]+)"', exported.asm.to_urdf())}
    assert found == exported.asm.to_urdf().count("<mesh ")  # a URI for each mesh element
    assert bool(sources) == (exported.asm.name == "meshy")
    copies = sorted(p.read_bytes() for p in (exported.dir / "meshes").glob("*")) if sources else []
    assert copies == sorted(s.read_bytes() for s in sources)
    folders = sorted(p.name for p in exported.dir.iterdir() if p.is_dir())
    cmake = exported.file("CMakeLists.txt").read_text()
    assert f"project({name})" in cmake and f"install(DIRECTORY {' '.join(folders)}\n" in cmake
    assert "ament_package()" in cmake


def test_the_same_robot_gives_the_same_package(exported: Exported, tmp_path: Path) -> None:
    """Exported again (elsewhere, same seed), every file is byte for byte the same."""
    again = export_ros2(exported.asm, tmp_path / exported.package.name, samples=EXPORT_SAMPLES)
    assert again.files == exported.package.files
    for rel in again.files:
        assert (again.out_dir / rel).read_bytes() == exported.file(rel).read_bytes(), rel


def test_a_package_replaces_its_own_folder_and_only_it(tmp_path: Path) -> None:
    """Exporting into a package export-ros2 wrote replaces it (a file it no longer writes
    disappears); a folder holding anything else is refused and left as it was."""
    from modrobot.errors import Ros2Error

    arm = Assembly.from_yaml(ROOT / "examples" / "hebi" / "a2085_06.yaml")
    out = tmp_path / "pkg"
    export_ros2(arm, out, "pkg", samples=20)
    (out / "config" / "kinematics.yaml").write_text("edited: true\n")
    export_ros2(arm, out, "pkg", samples=20)
    assert "edited" not in (out / "config" / "kinematics.yaml").read_text()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(Ros2Error, match=r"notes\.txt"):
        export_ros2(arm, out, "pkg", samples=20)
    assert (out / "notes.txt").read_text() == "mine"


def test_the_command_writes_the_package(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`modrobot export-ros2 SPEC -o DIR --name PKG` writes the package and says what it
    holds; a bad --name is one error line with exit status 2."""
    import argparse

    from modrobot import cli
    from modrobot.cli import ros2

    parser = argparse.ArgumentParser()
    parser.add_argument("--catalog", action="append", default=[])
    sub = parser.add_subparsers(dest="command")
    ros2.register(sub)
    spec = str(ROOT / "examples" / "hebi" / "a2085_06.yaml")
    args = parser.parse_args(
        [
            "export-ros2",
            spec,
            "-o",
            str(tmp_path / "kit"),
            "--name",
            "kit",
            "--samples",
            "50",
            "--maintainer",
            "Ada <ada@example.org>",
        ]
    )
    assert cli._COMMANDS["export-ros2"](args) == 0
    out = capsys.readouterr().out
    assert "wrote ROS 2 package kit: 6 joints" in out and "planning groups: arm, ee1" in out
    xml = (tmp_path / "kit" / "package.xml").read_text()
    assert '<maintainer email="ada@example.org">Ada</maintainer>' in xml
    assert (tmp_path / "kit" / "urdf" / "kit.urdf.xacro").is_file()


def test_the_docs_list_the_files_a_package_holds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """docs/ros2.md's Python example runs as written, and its file tree lists exactly the
    files that package holds (and meshes/, for robots with meshes)."""
    doc = (ROOT / "docs" / "ros2.md").read_text()
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    example = re.search(r"```python\n(from modrobot import.*?)```", doc, re.S)
    assert example is not None
    exec(compile(example.group(1), "docs/ros2.md", "exec"), {})
    assert capsys.readouterr().out.startswith("a2085_06 ['arm'] ")
    tree = re.search(r"```\n# file tree: ros2/a2085_06\n(.*?)```", doc, re.S)
    assert tree is not None
    listed = {line.split()[0] for line in tree.group(1).splitlines()}
    written = {p.relative_to("ros2/a2085_06").as_posix() for p in Path("ros2/a2085_06").rglob("*")}
    written = {
        p for p in written if not p.startswith(".") and p not in ("urdf", "config", "launch")
    }
    assert listed == written | {"meshes/"}


def test_the_xacro_command_of_the_launch_files_expands_it(exported: Exported) -> None:
    """xacro's command line, as the launch files run it (`xacro FILE prefix:=`, with the
    prefix's empty default, and `use_mock_hardware:=true`), gives the URDF that the
    xacro package's API gives."""
    import subprocess
    import sys

    xacro_file = exported.dir / "urdf" / f"{exported.package.name}.urdf.xacro"
    main = "import sys, xacro; sys.argv[0] = 'xacro'; xacro.main()"
    for argument in ("prefix:=", "use_mock_hardware:=true"):
        run = subprocess.run(
            [sys.executable, "-c", main, str(xacro_file), argument],
            capture_output=True,
            text=True,
            check=True,
        )
        got, want = ET.fromstring(run.stdout.encode()), ET.fromstring(exported.expanded().encode())
        assert ET.tostring(got) == ET.tostring(want)


@pytest.mark.parametrize(
    "spec",
    sorted(
        p.relative_to(ROOT).as_posix()
        for p in [*(ROOT / "examples").glob("*.yaml"), *(ROOT / "examples" / "hebi").glob("*.yaml")]
        if "\nmodules:" in p.read_text()
    ),
)
def test_every_example_robot_exports(spec: str, tmp_path: Path) -> None:
    """Each example robot (the SCARAs, the 6-DoF arm, the HEBI kits and Daisy)
    gives a package whose package.xml validates and whose xacro expands to its joints."""
    asm = Assembly.from_yaml(ROOT / spec)
    package = export_ros2(asm, tmp_path / asm.name, samples=20)
    ET.XMLSchema(ET.parse(str(SCHEMA))).assertValid(
        ET.parse(str(tmp_path / asm.name / "package.xml"))
    )
    ex = Exported(asm, package)
    _, joints = _links_and_joints(ex.expanded())
    assert [n for n, el in joints.items() if el.get("type") in MOVABLE] == list(asm.joint_names)
    assert package.groups.arms


def test_a_robot_without_joints_is_a_package_without_controllers(tmp_path: Path) -> None:
    """A base and a flange: the package has the joint state broadcaster alone, no arm, the
    flange as an end effector without arm, and launch files that still compile."""
    asm = Assembly.from_modules(["fixed_base", "tool_flange"], name="stub")
    package = export_ros2(asm, tmp_path / "stub", samples=20)
    assert package.groups.arms == () and package.groups.arm_joints == ()
    assert [e.parent_group for e in package.groups.end_effectors] == [None]
    doc = yaml.safe_load((tmp_path / "stub" / "config" / "ros2_controllers.yaml").read_text())
    assert list(doc) == ["controller_manager"]
    compile((tmp_path / "stub/launch/demo.launch.py").read_text(), "demo.launch.py", "exec")


def test_the_setup_assistants_rule_misses_rare_contacts_the_margin_does_not() -> None:
    """On Daisy, pairs never in collision over 1,000 samples (margin 0, the Setup
    Assistant's rule) include pairs that 2,000 fresh samples find in collision; never
    closer than the 5 cm margin over the same samples, none."""
    from modrobot.assembly.outputs.ros2.collisions import MARGIN, CollisionModel, disabled_pairs

    asm = Assembly.from_yaml(ROOT / "examples" / "hebi" / "daisy.yaml")
    kin, urdf = asm.kinematics(), asm.to_urdf()
    model = CollisionModel(kin, urdf)
    rng = np.random.default_rng(12345)
    hit = np.zeros(len(model.pairs), dtype=bool)
    for _ in range(CHECK_SAMPLES):
        hit |= model.colliding(kin.random_configuration(rng))
    found = {p for k, p in enumerate(model.pairs) if hit[k]}
    wrong = {}
    for margin in (0.0, MARGIN):
        disabled = disabled_pairs(kin, urdf, asm.home, samples=EXPORT_SAMPLES, margin=margin)
        wrong[margin] = {(d.link1, d.link2) for d in disabled if d.reason == "Never"} & found
    assert wrong[0.0] and not wrong[MARGIN]
