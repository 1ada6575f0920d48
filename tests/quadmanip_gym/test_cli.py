"""The `quadmanip` command line."""

import mujoco

from quadmanip_gym.cli import main


def test_model_export_writes_a_loadable_model(tmp_path, capsys):
    out = tmp_path / "m.xml"
    assert main(["model", "export", "--out", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert (m.nv, m.nu) == (25, 19)
    assert 93.0 <= m.body_mass.sum() <= 97.5
    for site in ("end_effector", "lf_foot", "rf_foot", "lh_foot", "rh_foot"):
        m.site(site)
    arm = [m.actuator(f"gen3_joint_{i}").ctrlrange[1] for i in range(1, 8)]
    assert arm == [39.0] * 4 + [9.0] * 3


def test_model_info(capsys):
    assert main(["model", "info"]) == 0
    text = capsys.readouterr().out
    assert "25 DoF" in text and "end_effector" in text and "gen3_joint_7" in text


def test_bad_config_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "robot.yaml"
    bad.write_text("friction: -1\n")
    assert main(["--robot-config", str(bad), "model", "info"]) == 2
    err = capsys.readouterr().err
    assert "friction" in err and "greater than 0" in err
