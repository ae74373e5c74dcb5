"""``klfd inspect``: what a session directory, an MCAP demonstration and a
model file hold, and one-line errors for what is none of them."""

from workstation.cli.main import main


def test_session_directory_lists_demonstrations_and_artefacts(learned_small_scoop, capsys):
    assert main(["inspect", str(learned_small_scoop)]) == 0
    out = capsys.readouterr().out
    assert "skill scoop, 2 demonstrations" in out
    assert "demos/000.mcap" in out and "demos/001.mcap" in out
    assert "model/klfd.spd.json" in out and "absent" in out  # no learn.rrd: learned with --no-recording


def test_mcap_file_shows_channels_metadata_and_the_urdf_attachment(learned_small_scoop, capsys):
    assert main(["inspect", str(learned_small_scoop / "demos" / "000.mcap")]) == 0
    out = capsys.readouterr().out
    assert "/joint_states" in out and "sensor_msgs/msg/JointState" in out
    assert "metadata klfd.demo" in out and "attachment robot.urdf" in out


def test_models_are_summarised(learned_small_scoop, capsys):
    assert main(["inspect", str(learned_small_scoop / "model" / "klfd.spd.json")]) == 0
    assert "SPD with" in capsys.readouterr().out
    assert main(["inspect", str(learned_small_scoop / "model" / "gmm_gmr.json")]) == 0
    assert "GMM+GMR with" in capsys.readouterr().out


def test_truncated_mcap_and_unknown_files_get_one_line_errors(learned_small_scoop, tmp_path, capsys):
    data = (learned_small_scoop / "demos" / "000.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert main(["inspect", str(cut)]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith(f"klfd inspect: {cut}:") and "\n" not in error
    other = tmp_path / "notes.txt"
    other.write_text("x")
    assert main(["inspect", str(other)]) == 2
    assert "expected a session directory" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "missing")]) == 2
    assert "no such file" in capsys.readouterr().err
