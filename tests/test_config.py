"""Bad scene files end in a one-line error naming the file or key, exit code 2, no traceback."""

import subprocess
import sys
from pathlib import Path

import pytest

from cells import cell_data, write_cell
from tetherplan.cell.config import load_cell
from tetherplan.errors import ConfigError


def scene_with(tmp_path: Path, mutate) -> Path:
    data = cell_data()
    mutate(data)
    return write_cell(tmp_path, data, "scene.yaml")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tetherplan.cli", *args], capture_output=True, text=True)


def test_default_scene_loads():
    scene = load_cell()
    assert scene.anchor[2] > scene.table_top_z
    assert scene.tool_mesh.is_file()


CASES = {
    "unknown key": (lambda d: d["table"].update(colour="red"), "table: unknown key 'colour'"),
    "wrong type": (lambda d: d["table"].update(top_z_m="high"), "table.top_z_m: 'high' is not of type 'number'"),
    "non-finite": (lambda d: d["balancer"].update(tension_n=float("inf")), "balancer.tension_n: inf is not a finite number"),
    "missing key": (lambda d: d.pop("cable"), "'cable' is a required property"),
    "missing file": (lambda d: d["tool"].update(mesh="nowhere.stl"), "tool.mesh: file not found"),
    "bad range": (lambda d: d["balancer"].update(min_extension_m=2.0), "balancer.min_extension_m: must be below"),
    "home outside limits": (
        lambda d: d["robot"]["arms"]["left"].update(home_deg=[400, 0, 0, 0, 0, 0]),
        "robot.arms.left.home_deg: shoulder_pan_joint at 400 deg is past its upper limit 25 deg",
    ),
    "clearance too wide": (lambda d: d["cable"].update(clearance_m=0.5), "cable.clearance_m: 0.5 is greater than the maximum of 0.1"),
}


def test_the_cable_obstacle_starts_on_the_stiff_line_sags_and_is_widened_by_the_clearance(tmp_path, cell):
    import numpy as np

    from tetherplan.cell.collision import CABLE_PREFIX
    from tetherplan.cell.query import CollisionQuery

    scene = cell.config
    assert scene.cable_clearance == pytest.approx(0.02)
    bare = scene_with(tmp_path, lambda d: d["cable"].pop("clearance_m"))
    assert load_cell(bare).cable_clearance == scene.cable_clearance  # the default when left out
    capsules = [o.geometry for o in cell.collision.geom.geometryObjects if o.name.startswith(CABLE_PREFIX)]
    assert [c.radius for c in capsules] == pytest.approx([scene.cable_radius + scene.cable_clearance] * len(capsules))
    # A tool lying with its connection normal along +x: the first piece leaves from p_c + exempt x ...
    world_T_tool = np.eye(4)
    world_T_tool[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    world_T_tool[:3, 3] = [0.30, -0.15, 1.25]
    checker = cell.prepare(CollisionQuery(world_T_tool=world_T_tool))
    columns, _ = checker._batch(cell.robot.q_home[None], world_T_tool[None])
    relief = world_T_tool[:3, 3] + scene.cable_exempt * world_T_tool[:3, 2]
    # ... turned onto the stiff cable's line: 2·sqrt(EI/F)·sin(ψ/2) across the chord, towards z_t (an elastica)
    u = (scene.anchor - relief) / np.linalg.norm(scene.anchor - relief)
    psi = np.arccos(world_T_tool[:3, 2] @ u)
    across = world_T_tool[:3, 2] - np.cos(psi) * u
    end = relief + 2 * np.sqrt(scene.cable_bending_stiffness / scene.tension) * np.sin(psi / 2) * across / np.linalg.norm(across)
    assert np.linalg.norm(end - relief) > 0.025  # ψ ≈ 80° here: 2.9 cm
    span = np.linalg.norm(scene.anchor - end)
    b = (scene.anchor - end) / span
    # ... and hangs below the chord as the cable's weight bends it: w s (L - s) cos(a) / 2F, across the chord, downwards
    down = b[2] * b - [0.0, 0.0, 1.0]
    cos_a = np.linalg.norm(down)
    sag = lambda s: scene.cable_mass_per_m * 9.81 / (2 * scene.tension) * cos_a * s * (span - s)
    h = capsules[0].halfLength
    # The first piece of the line (1; the knee is 0) runs between its ends on that curve ...
    np.testing.assert_allclose(columns[26:29, 0], end + b * h + down / cos_a * (sag(0.0) + sag(2 * h)) / 2, atol=1e-12)
    assert sag(span / 2) > 0.001  # a steep 0.7 m span: 1.5 mm at its middle
    # ... and the knee from the strain relief's end towards the line's point one piece along it, over the turn.
    knee = end + b * 2 * h + down / cos_a * sag(2 * h) - relief
    np.testing.assert_allclose(columns[19:22, 0], relief + knee / np.linalg.norm(knee) * h, atol=1e-12)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scene_is_named(tmp_path, case):
    mutate, message = CASES[case]
    path = scene_with(tmp_path, mutate)
    with pytest.raises(ConfigError) as err:
        load_cell(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)


def _drop_wrist_3(data):
    for arm in data["robot"]["arms"].values():
        arm["joints"] = arm["joints"][:5]
        arm["home_deg"], arm["ik"] = arm["home_deg"][:5], "numeric"
        arm["joint_limits_deg"] = {k: v[:5] for k, v in arm["joint_limits_deg"].items()}
    data["motion"] = {**data["motion"], "velocity_deg_s": data["motion"]["velocity_deg_s"][:5],
                      "acceleration_deg_s2": data["motion"]["acceleration_deg_s2"][:5]}  # fmt: skip


def _fixed_as_arm_joint(data):
    arm = data["robot"]["arms"]["left"]
    arm["joints"] = [*arm["joints"][:5], "wrist_3_link-tool0_fixed_joint"]


TRAPS = {
    "an arm's base sunk into the table": (
        lambda d: d["table"].update(top_z_m=1.65, thickness_m=0.1),
        "robot.arms.left.mount: left_base_link is",  # the mount at z 1.61: the base's hull 4 cm below the top
        "cm into table",
    ),
    "an arm missing its last joint": (_drop_wrist_3, "robot.arms.left.joints: 'wrist_3_joint' moves 'tool0' but is not listed", ""),
    "a fixed joint listed as an arm joint": (
        _fixed_as_arm_joint,
        "robot.arms.left.joints: 'wrist_3_link-tool0_fixed_joint' is a fixed joint in the URDF",
        "",
    ),
    "a misspelt key": (
        lambda d: d["robot"]["arms"]["left"].update(homedeg=d["robot"]["arms"]["left"].pop("home_deg")),
        "robot.arms.left: unknown key 'homedeg' (did you mean 'home_deg'?)",
        "",
    ),
}


@pytest.mark.parametrize("case", sorted(TRAPS))
def test_scene_refuses_a_cell_mistake_by_name(tmp_path, case):
    """Mistakes release 0.8's ``scene`` called valid: exit code 2, one line naming the key and what is wrong."""
    mutate, message, rest = TRAPS[case]
    run = cli("cell", "check", "--cell", str(scene_with(tmp_path, mutate)))
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and message in run.stderr and rest in run.stderr, run.stderr


def test_scene_exits_1_for_a_home_in_collision_without_calling_the_cell_valid(tmp_path):
    run = cli(
        "cell",
        "check",
        "--cell",
        str(scene_with(tmp_path, lambda d: d["robot"]["arms"]["left"].update(home_deg=[-65, -146, -140, -7, -130, -123]))),
    )
    assert run.returncode == 1 and "home configuration collides: frame_torso with left_gripper_palm" in run.stdout
    assert "valid" not in run.stdout.splitlines()[-1]


def test_malformed_yaml(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text("robot: [unclosed\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_cell(path)


@pytest.mark.parametrize("content", [None, "robot: [unclosed\n", "table: {colour: red}\n"])
def test_cli_reports_bad_scene_in_one_line(tmp_path, content):
    path = tmp_path / "scene.yaml"
    if content is not None:
        path.write_text(content)
    result = cli("cell", "check", "--cell", str(path))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tetherplan: error: ") and str(path) in lines[0]
    assert "Traceback" not in result.stderr


def test_the_old_scene_option_still_names_the_cell_and_says_it_is_deprecated():
    from tetherplan.cell.config import DEFAULT_CELL

    result = cli("scene", "--scene", str(DEFAULT_CELL))
    assert result.returncode == 0, result.stderr
    assert result.stderr.strip().splitlines() == [
        "tetherplan: warning: --scene is deprecated: use --cell",
        "tetherplan: warning: tetherplan scene is deprecated: use tetherplan cell check",
    ]
    assert result.stdout == cli("cell", "check", "--cell", str(DEFAULT_CELL)).stdout
