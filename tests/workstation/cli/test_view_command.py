"""``klfd view`` (workstation/cli/view.py, viewer_blueprints/viewer_process.py): the
web viewer is served on 127.0.0.1 only with the recording's blueprint, the
printed address answers, Ctrl-C stops the whole process group, and bad
input gets a one-line error."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from urllib.parse import parse_qs, urlparse

import pytest

from viewer_blueprints import viewer_process as vp
from viewer_blueprints.recording_files import application_id, new_recording, save_blueprints
from viewer_blueprints.teaching_view import teaching_blueprint
from workstation.cli.main import main


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "teach.rrd"
    rec = new_recording("teach")
    rec.save(str(path))
    import rerun as rr

    rec.log("/world/point", rr.Points3D([[0.0, 0.0, 0.0]]), static=True)
    rec.flush()
    rec.disconnect()
    save_blueprints(path, application_id("teach"), teaching_blueprint("robot"), {"scene": teaching_blueprint()})
    return path


def _listening_addresses(pids: set[int]) -> list[tuple[str, int]]:
    """Local (address, port) of every listening TCP socket of ``pids``, from /proc."""
    inodes = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
        except (FileNotFoundError, PermissionError):
            continue
    found = []
    for table, family in (("/proc/net/tcp", socket.AF_INET), ("/proc/net/tcp6", socket.AF_INET6)):
        with open(table) as stream:
            next(stream)
            for line in stream:
                fields = line.split()
                if fields[3] != "0A" or fields[9] not in inodes:  # 0A = LISTEN
                    continue
                address, port = fields[1].split(":")
                raw = bytes.fromhex(address)
                if family == socket.AF_INET:
                    host = socket.inet_ntop(family, raw[::-1])
                else:
                    host = socket.inet_ntop(family, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
                found.append((host, int(port, 16)))
    return found


def _group_pids(pgid: int) -> set[int]:
    pids = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stream:
                    fields = stream.read().rsplit(")", 1)[1].split()
                if int(fields[2]) == pgid and fields[0] != "Z":
                    pids.add(int(entry))
            except (FileNotFoundError, ProcessLookupError, IndexError):
                continue
    return pids


@pytest.mark.slow
def test_web_viewer_on_loopback_with_blueprint_and_ctrl_c_stops_everything(recording):
    port = vp.free_port()
    process = subprocess.Popen([sys.executable, "-m", "workstation.cli.main", "view", str(recording), "--web",
                                "--port", str(port)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                               env=dict(os.environ, RERUN_DISABLE_ANALYTICS="1"))
    try:
        banner = process.stdout.readline()
        address = process.stdout.readline().strip()
        assert "teach.rbl" in banner and "127.0.0.1 only" in banner, banner
        parsed = urlparse(address)
        assert parsed.hostname == "127.0.0.1" and parsed.port == port
        source = urlparse(parse_qs(parsed.query)["url"][0])
        assert source.hostname == "127.0.0.1" and source.path == "/proxy"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as reply:
            assert reply.status == 200 and b"<html" in reply.read(4096).lower()
        viewer_groups = {os.getpgid(pid) for pid in _all_descendants(process.pid)}
        listening = [a for g in viewer_groups for a in _listening_addresses(_group_pids(g))]
        listening += _listening_addresses({process.pid})  # the checked port the browser uses (viewer and data)
        assert source.port == port and port in {p for _, p in listening} and len(listening) == 3
        assert all(host == "127.0.0.1" for host, _ in listening), listening
        command_lines = [open(f"/proc/{pid}/cmdline").read().split("\0") for g in viewer_groups
                         for pid in _group_pids(g)]
        assert any("rerun_cli" in line and line[-2] == vp.STANDARD_INPUT for line in command_lines), command_lines
        os.kill(process.pid, signal.SIGINT)
        process.wait(timeout=20)
        time.sleep(0.3)
        assert all(not _group_pids(g) for g in viewer_groups), "viewer processes left running"
        assert "stopping the viewer" in process.stderr.read()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def _all_descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stream:
                    parent = int(stream.read().rsplit(")", 1)[1].split()[1])
                children.setdefault(parent, []).append(int(entry))
            except (FileNotFoundError, ProcessLookupError):
                continue
    found, stack = set(), [pid]
    while stack:
        for child in children.get(stack.pop(), []):
            found.add(child)
            stack.append(child)
    return found


def test_view_picks_the_blueprint_beside_the_recording(recording):
    assert vp.blueprint_for(recording) == recording.with_suffix(".rbl")
    assert vp.blueprint_for(recording, "scene").name == "teach.scene.rbl"
    command = vp.viewer_command(recording, vp.blueprint_for(recording), web=True, web_port=9999, grpc_port=5555)
    assert command[:3] == [sys.executable, "-m", "rerun_cli"]
    assert command[command.index("--bind") + 1] == "127.0.0.1" and "--serve-web" in command
    # named files each load as their own data source; streamed, the blueprint applies
    assert command[-1] == vp.STANDARD_INPUT
    assert vp.streamed_files(recording, vp.blueprint_for(recording)) == [recording, recording.with_suffix(".rbl")]
    native = vp.viewer_command(recording, None, web=False, web_port=9999, grpc_port=5555)
    assert "--serve-web" not in native and native[native.index("--bind") + 1] == "127.0.0.1"
    assert vp.streamed_files(recording, None) == [recording]
    demo = recording.with_name("000.mcap")
    assert vp.viewer_command(demo, None, web=False, web_port=9999, grpc_port=5555)[-1] == str(demo)
    assert vp.streamed_files(demo, None) == []


def test_display_detection():
    assert vp.has_display({"DISPLAY": ":0"}) and vp.has_display({"WAYLAND_DISPLAY": "wayland-0"})
    assert not vp.has_display({}) and not vp.has_display({"DISPLAY": ""})


def test_address_points_the_web_viewer_at_the_local_data_server():
    assert vp.web_address(9090, 4321) == "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A4321%2Fproxy"


@pytest.mark.parametrize(("arguments", "message"), [
    (["missing.rrd"], "no such recording"),
    (["{dir}/teach.rbl"], "expected a .rrd recording or a .mcap demonstration file"),
    (["{dir}/teach.rrd", "--view", "nope"], "no blueprint for view 'nope' (found: teach.scene.rbl)"),
    (["{dir}/teach.rrd", "--web", "--port", "0"], "--port: expected a port number"),
    (["{dir}/teach.rrd", "--web", "--grpc-port", "5555"], "--grpc-port: expected one of the ports browsers refuse"),
])
def test_bad_input_is_a_one_line_error(recording, capsys, arguments, message):
    code = main(["view", *[a.format(dir=recording.parent) for a in arguments]])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0] and err[0].startswith("klfd view: ")


def test_the_viewer_finds_the_shipped_ros_packages_first(monkeypatch):
    from ros_packages import ROS_PACKAGE_PATH

    environment = vp.viewer_environment({"ROS_PACKAGE_PATH": f"/opt/ws/src{os.pathsep}{ROS_PACKAGE_PATH}", "A": "b"})
    assert environment["ROS_PACKAGE_PATH"].split(os.pathsep) == [str(ROS_PACKAGE_PATH), "/opt/ws/src"]
    assert environment["A"] == "b" and environment["RERUN_DISABLE_ANALYTICS"] == "1"
    assert vp.viewer_environment({})["ROS_PACKAGE_PATH"] == str(ROS_PACKAGE_PATH)


def test_a_demonstration_file_is_accepted_without_views(tmp_path, capsys):
    demo = tmp_path / "000.mcap"
    demo.write_bytes(b"")
    assert main(["view", str(demo), "--view", "alignment"]) == 2
    assert "a demonstration file has no saved views" in capsys.readouterr().err
    assert main(["view", str(demo), "--web", "--port", "0"]) == 2  # past the file checks, stopped at the port
    assert "--port: expected a port number" in capsys.readouterr().err


def test_a_busy_web_port_is_reported(recording, capsys):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code = main(["view", str(recording), "--web", "--port", str(port)])
    assert code == 2 and f"port {port} on 127.0.0.1 is in use" in capsys.readouterr().err
