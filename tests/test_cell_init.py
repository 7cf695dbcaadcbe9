"""``tetherplan cell init`` from example-robot-data's URDFs: a two-Panda cell (its fingers measured from the URDF) and a
two-UR5 cell that pass ``scene``, plan ``--goal 1`` and pass ``check``; the Panda's exports name ``panda_joint1…7``."""

import json
import subprocess
import sys

import pytest
import yaml

from tetherplan.errors import ConfigError
from tetherplan.service.cell_init import Layout, init_cell

PANDA = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
UR5 = "package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module", params=[("panda", PANDA, "panda_hand"), ("ur5", UR5, "tool0")], ids=["panda", "ur5"])
def initialised(request, tmp_path_factory):
    name, urdf, flange = request.param
    folder = tmp_path_factory.mktemp(name)
    run = cli("cell", "init", "--urdf", urdf, "--flange", flange, "--out", str(folder / f"{name}.yaml"))
    assert run.returncode == 0, run.stderr
    return name, folder, run.stdout


def test_the_cell_passes_scene_plans_goal_1_and_passes_check(initialised):
    name, folder, stdout = initialised
    cell = folder / f"{name}.yaml"
    assert "goal 1 plans" in stdout and (folder / f"{name}_poses.yaml").is_file() and (folder / f"{name}.srdf").is_file()
    scene = cli("cell", "check", "--cell", str(cell))
    assert scene.returncode == 0 and "valid; home configuration collision-free" in scene.stdout, scene.stdout + scene.stderr
    plan = cli("plan", "--cell", str(cell), "--goal", "1", "--out", str(folder / "plan.json"))
    assert plan.returncode == 0 and "success" in plan.stdout, plan.stdout + plan.stderr
    check = cli("check", str(folder / "plan.json"))
    assert check.returncode == 0, check.stdout


def test_the_panda_gripper_is_measured_and_its_exports_use_its_own_joint_names(initialised):
    name, folder, _ = initialised
    if name != "panda":
        pytest.skip("the Panda's gripper and names")
    data = yaml.safe_load((folder / "panda.yaml").read_text())
    gripper = data["gripper"]
    assert gripper["finger_joints"]["left"] == {"panda_finger_joint1": 1, "panda_finger_joint2": 1}
    assert gripper["stroke_m"] == pytest.approx(0.08) and gripper["zero_opening_m"] == 0.0
    assert gripper["tcp_z_m"] == pytest.approx(0.1034)  # the URDF's panda_hand_tcp
    plan = folder / "plan.json"
    if not plan.is_file():
        assert cli("plan", "--cell", str(folder / "panda.yaml"), "--goal", "1", "--out", str(plan)).returncode == 0
    run = cli("export", str(plan), "--format", "trajectory-json", "--out", str(folder / "arm.json"))
    assert run.returncode == 0, run.stderr
    for arm in ("left", "right"):
        names = json.loads((folder / f"arm_{arm}.json").read_text())["joint_names"]
        assert names == [f"panda_joint{k}" for k in range(1, 8)]
    assert json.loads(plan.read_text())["joint_names"][0] == "left_panda_joint1"  # the plan keeps the cell's names


def test_cell_init_refuses_a_flange_the_urdf_lacks_and_writes_nothing(tmp_path):
    with pytest.raises(ConfigError, match="--flange: .* has no link 'panda_wrist'"):
        init_cell(PANDA, "panda_wrist", tmp_path / "c.yaml", Layout())
    assert not list(tmp_path.iterdir())
    run = cli("cell", "init", "--urdf", PANDA, "--flange", "panda_wrist", "--out", str(tmp_path / "c.yaml"))
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "panda_wrist" in run.stderr


GRIPPER_ON_UR5 = """
  <link name="grip_palm"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.06 0.1 0.06"/></geometry></collision></link>
  <joint name="grip_mount" type="fixed"><parent link="tool0"/><child link="grip_palm"/></joint>
  <link name="finger_l"><collision><origin xyz="0 0.02 0.09"/><geometry><box size="0.02 0.01 0.05"/></geometry></collision></link>
  <link name="finger_r"><collision><origin xyz="0 -0.02 0.09"/><geometry><box size="0.02 0.01 0.05"/></geometry></collision></link>
  <joint name="finger_l_joint" type="prismatic"><parent link="grip_palm"/><child link="finger_l"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <joint name="finger_r_joint" type="prismatic"><parent link="grip_palm"/><child link="finger_r"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" effort="10" velocity="0.1"/></joint>
"""


def ur5_with_gripper(folder):
    from tetherplan.cell.parts import package_share_dir

    source = package_share_dir() / "example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    text = source.read_text().replace("package://example-robot-data/", f"{package_share_dir()}/example-robot-data/")
    path = folder / "robots" / "ur5_grip.urdf"
    path.parent.mkdir(parents=True)
    path.write_text(text.replace("</robot>", GRIPPER_ON_UR5 + "</robot>"))
    return path


def test_a_gripper_with_a_gap_and_a_finger_that_opens_negative_is_measured(tmp_path):
    """Jaws 30 mm apart with their joints at 0 (inner faces at ±15 mm), the right finger opening as its joint goes
    negative: gains +1 and -1, the stroke 30 + 2·40 mm."""
    import pinocchio as pin

    from tetherplan.cell.gripper_survey import survey
    from tetherplan.cell.parts import package_share_dir

    path = ur5_with_gripper(tmp_path)
    model = pin.buildModelFromUrdf(str(path))
    geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=[str(package_share_dir())])
    gripper = survey(model, geom, "tool0", str(path)).gripper
    assert gripper["finger_joints"] == {"finger_l_joint": 1, "finger_r_joint": -1}
    assert gripper["zero_opening_m"] == pytest.approx(0.03) and gripper["stroke_m"] == pytest.approx(0.11)
    assert type(gripper["stroke_m"]) is float and type(gripper["zero_opening_m"]) is float
    assert gripper["min_opening_m"] == pytest.approx(0.03)


def test_cell_init_takes_a_relative_urdf_path_and_refuses_a_second_arm_with_another_gripper(tmp_path):
    path = ur5_with_gripper(tmp_path)
    (tmp_path / "cells").mkdir()
    run = cli("cell", "init", "--urdf", "robots/ur5_grip.urdf", "--flange", "tool0", "--out", "cells/grip.yaml", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    written = yaml.safe_load((tmp_path / "cells/grip.yaml").read_text())
    assert written["robot"]["arms"]["left"]["urdf"] == str(path)  # absolute: the cell lives elsewhere
    assert cli("cell", "check", "--cell", str(tmp_path / "cells/grip.yaml")).returncode == 0
    with pytest.raises(ConfigError, match="--second-urdf: its gripper differs"):
        init_cell(str(path), "tool0", tmp_path / "two.yaml", Layout(), (UR5, "tool0"))
