"""Robot description files for the teaching world (§5.2): the KUKA iiwa arm of
``pybullet_data`` with a tool rigidly attached to its flange.

Two tools:

- ``"spoon"`` (scooping and pouring): a 15 cm handle along the flange axis and
  a scoop bent 45° up from it, as on the paper's Simon robot (Fig. 7a/b).
  The scoop is a 7 cm long, 6 cm wide tray with 2.5 cm side and back walls and
  a 1.2 cm front lip, built from boxes (one compound collision shape).
- ``"holder"`` (placing): a 5 × 5 × 1 cm plate on the flange; the block itself
  is a separate body held under it by a fixed constraint (see
  ``recorder.world.objects``), so that it can be released.

Each URDF ends in a massless-looking fixed link ``tool`` (1 g, so pybullet
keeps it as a link): the *tool frame* that the virtual teacher's hand pulls,
that demonstrations record, and that the replay controller tracks.

Tool frame (decision, the paper does not define one):
  spoon: origin at the centre of the scoop floor's upper surface; x along the
  scoop towards its front lip, z the scoop's opening normal (up when the
  scoop is level), y = z × x.  The handle runs from the flange to the back of
  the scoop; seen from the tool frame it points along ``-(cos45 x - sin45 z)``
  back to the flange, i.e. with a level scoop the flange sits behind and
  above it.
  holder: origin at the held block's centre; axes parallel to the flange
  frame (z along the flange axis, pointing away from the arm).

For the simulation, mesh paths are made absolute (into ``pybullet_data``)
and the joints' ``damping`` is set to 0 (the world adds its own damping; see
``recorder.world.world``). For the recordings, :func:`description_urdf_text`
gives the same robot as a viewer needs it on any machine: meshes named by
``package://klfd_description/meshes/...`` URIs of the description package
the project ships (``ros_packages``; its meshes are ``pybullet_data``'s
visual meshes, unchanged), and no ``<collision>`` elements (viewers that
draw both, as Rerun's URDF loader does, show them on top of each other;
the collision shapes are the simulation's, not part of the record). The
generated files are written to a cache directory
(``$KLFD_CACHE_DIR`` or ``~/.cache/klfd/assets``) under a name that contains
a hash of their text, by writing a temporary file and renaming it, so
concurrent processes never see a half-written file.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import tempfile
from pathlib import Path

import pybullet_data

ARM_URDF_RELATIVE = "kuka_iiwa/model.urdf"
FLANGE_LINK = "lbr_iiwa_link_7"
FLANGE_OFFSET = 0.045
"""Distance (m) of the flange face from the ``lbr_iiwa_link_7`` frame along
its z axis (measured from the link's collision box)."""

HANDLE_LENGTH = 0.15
"""Spoon handle length (m), flange face to the back of the scoop."""
BEND_ANGLE = math.radians(45.0)
"""Angle (rad) by which the scoop is bent up from the handle axis."""
SCOOP_LENGTH = 0.07
SCOOP_WIDTH = 0.06
SCOOP_WALL_HEIGHT = 0.025
SCOOP_LIP_HEIGHT = 0.012
SCOOP_THICKNESS = 0.004
SPOON_MASS = 0.12

HOLDER_SIZE = (0.05, 0.05, 0.01)
BLOCK_SIZE = (0.04, 0.04, 0.04)
"""Edge lengths (m) of the block placed by the ``place`` skill."""
HOLDER_MASS = 0.05

TOOLS = ("spoon", "holder")


def _vec(v) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def _box(xyz, size, rpy=(0.0, 0.0, 0.0), rgba=(0.75, 0.75, 0.78, 1.0)) -> str:
    origin = f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'
    geometry = f'<geometry><box size="{_vec(size)}"/></geometry>'
    return (
        f"    <visual>{origin}{geometry}"
        f'<material name="tool"><color rgba="{_vec(rgba)}"/></material></visual>\n'
        f"    <collision>{origin}{geometry}</collision>\n"
    )


def _inertial(mass: float, xyz, half_sizes) -> str:
    """Solid-box inertia for a link of ``mass`` kg with half extents (m)."""
    a, b, c = half_sizes
    ixx = mass * (b * b + c * c) / 3.0
    iyy = mass * (a * a + c * c) / 3.0
    izz = mass * (a * a + b * b) / 3.0
    return (
        f'    <inertial><origin xyz="{_vec(xyz)}" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
        f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>\n'
    )


def _fixed_joint(name: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return (
        f'  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/></joint>\n'
    )


def _tool_frame_link() -> str:
    return '  <link name="tool">\n' + _inertial(0.001, (0, 0, 0), (0.005, 0.005, 0.005)) + "  </link>\n"


def spoon_tool_offset() -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Pose of the spoon's tool frame in the spoon link frame (flange face).

    Returns ``(xyz (3,) m, rpy (3,) rad)``. The scoop's forward axis is the
    handle axis (z) bent by ``BEND_ANGLE`` towards +y; its opening normal is
    perpendicular, also in the y-z plane; tool y is the flange x axis.
    """
    s, c = math.sin(BEND_ANGLE), math.cos(BEND_ANGLE)
    forward = (0.0, s, c)
    normal = (0.0, c, -s)
    half = SCOOP_LENGTH / 2.0 + SCOOP_THICKNESS
    end = (0.0, 0.0, HANDLE_LENGTH)
    origin = tuple(end[i] + half * forward[i] + 0.5 * SCOOP_THICKNESS * normal[i] for i in range(3))
    rpy = _rpy_from_columns(forward, (1.0, 0.0, 0.0), normal)
    return origin, rpy


def _rpy_from_columns(x_axis, y_axis, z_axis) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of the rotation
    whose columns are the given unit axes."""
    r = [[x_axis[i], y_axis[i], z_axis[i]] for i in range(3)]
    pitch = math.asin(max(-1.0, min(1.0, -r[2][0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(r[2][1], r[2][2])
        yaw = math.atan2(r[1][0], r[0][0])
    else:
        roll = math.atan2(-r[1][2], r[1][1])
        yaw = 0.0
    return roll, pitch, yaw


def scoop_boxes() -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """The scoop's boxes as ``(centre (3,), size (3,))`` in the tool frame (m):
    floor, two side walls, back wall, front lip."""
    L, W, H, T = SCOOP_LENGTH, SCOOP_WIDTH, SCOOP_WALL_HEIGHT, SCOOP_THICKNESS
    lip = SCOOP_LIP_HEIGHT
    return [
        ((0.0, 0.0, -T / 2.0), (L + 2 * T, W + 2 * T, T)),
        ((0.0, W / 2.0 + T / 2.0, H / 2.0), (L + 2 * T, T, H)),
        ((0.0, -W / 2.0 - T / 2.0, H / 2.0), (L + 2 * T, T, H)),
        ((-L / 2.0 - T / 2.0, 0.0, H / 2.0), (T, W + 2 * T, H)),
        ((L / 2.0 + T / 2.0, 0.0, lip / 2.0), (T, W + 2 * T, lip)),
    ]


def _spoon_links() -> str:
    origin, rpy = spoon_tool_offset()
    handle_w, handle_t = 0.014, 0.006
    handle = _box((0.0, 0.0, HANDLE_LENGTH / 2.0), (handle_t, handle_w, HANDLE_LENGTH))
    scoop = "".join(_box(centre, size) for centre, size in scoop_boxes())
    L, W, H = SCOOP_LENGTH, SCOOP_WIDTH, SCOOP_WALL_HEIGHT
    handle_mass = SPOON_MASS * 0.4
    return (
        _fixed_joint("spoon_mount", FLANGE_LINK, "spoon_handle", (0.0, 0.0, FLANGE_OFFSET))
        + '  <link name="spoon_handle">\n'
        + _inertial(handle_mass, (0.0, 0.0, HANDLE_LENGTH / 2.0), (handle_t / 2, handle_w / 2, HANDLE_LENGTH / 2))
        + handle
        + "  </link>\n"
        + _fixed_joint("spoon_bend", "spoon_handle", "tool", origin, rpy)
        + '  <link name="tool">\n'
        + _inertial(SPOON_MASS - handle_mass, (0.0, 0.0, H / 4.0), (L / 2, W / 2, H / 2))
        + scoop
        + "  </link>\n"
    )


def _holder_links() -> str:
    hx, hy, hz = HOLDER_SIZE
    return (
        _fixed_joint("holder_mount", FLANGE_LINK, "holder", (0.0, 0.0, FLANGE_OFFSET))
        + '  <link name="holder">\n'
        + _inertial(HOLDER_MASS, (0.0, 0.0, hz / 2.0), (hx / 2, hy / 2, hz / 2))
        + _box((0.0, 0.0, hz / 2.0), HOLDER_SIZE, rgba=(0.3, 0.3, 0.3, 1.0))
        + "  </link>\n"
        + _fixed_joint("holder_tool", "holder", "tool", (0.0, 0.0, hz + BLOCK_SIZE[2] / 2.0 + 0.001))
        + _tool_frame_link()
    )


def robot_urdf_text(tool: str) -> str:
    """The URDF text of the iiwa arm with ``tool`` ("spoon" or "holder")."""
    if tool not in TOOLS:
        raise ValueError(f"tool: expected one of {TOOLS}, got {tool!r}")
    data = Path(pybullet_data.getDataPath())
    text = (data / ARM_URDF_RELATIVE).read_text()
    mesh_dir = (data / ARM_URDF_RELATIVE).parent
    text = re.sub(r'filename="([^"/][^"]*)"', lambda m: f'filename="{(mesh_dir / m.group(1)).as_posix()}"', text)
    text = re.sub(r'<dynamics damping="[^"]*"/>', '<dynamics damping="0" friction="0"/>', text)
    text = text.replace('<robot name="lbr_iiwa"', f'<robot name="lbr_iiwa_{tool}"', 1)
    extra = _spoon_links() if tool == "spoon" else _holder_links()
    head, tail = text.rsplit("</robot>", 1)
    return head + extra + "</robot>" + tail


DESCRIPTION_MESHES = "meshes"
"""Folder of the visual meshes in the description package."""
_COLLISION = re.compile(r"[ \t]*<collision>.*?</collision>[ \t]*\n?", re.DOTALL)
_MESH_FILE = re.compile(r'filename="([^"]*)"')


def description_urdf_text(tool: str) -> str:
    """The URDF of the arm with ``tool`` as the recordings carry it (see the
    module docstring): visual meshes by ``package://`` URI, no collision
    elements. Joints, links, inertials and tool geometry equal
    :func:`robot_urdf_text`'s."""
    from ros_packages import DESCRIPTION_PACKAGE, package_dir, package_uri

    text = _COLLISION.sub("", robot_urdf_text(tool))
    meshes = package_dir(DESCRIPTION_PACKAGE) / DESCRIPTION_MESHES

    def portable(match: re.Match) -> str:
        name = Path(match.group(1)).name
        if not (meshes / name).is_file():
            raise FileNotFoundError(f"{meshes / name}: mesh {name} of the {tool} URDF is not in "
                                    "the description package")
        return f'filename="{package_uri(DESCRIPTION_PACKAGE, f"{DESCRIPTION_MESHES}/{name}")}"'

    return _MESH_FILE.sub(portable, text)


def description_urdf_name(tool: str) -> str:
    """File name of the ``tool``'s URDF in the description package's ``urdf/``."""
    return f"iiwa_{tool}.urdf"


def cache_dir() -> Path:
    """Directory for generated assets (created if missing)."""
    root = os.environ.get("KLFD_CACHE_DIR")
    path = Path(root) if root else Path.home() / ".cache" / "klfd" / "assets"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        path = Path(tempfile.gettempdir()) / "klfd-assets"
        path.mkdir(parents=True, exist_ok=True)
    return path


def robot_urdf_path(tool: str) -> Path:
    """Write (once) and return the path of the arm-with-``tool`` URDF."""
    return cached_urdf(f"iiwa_{tool}", robot_urdf_text(tool))


def cached_urdf(stem: str, text: str) -> Path:
    """``text`` as the cache file ``STEM_HASH.urdf`` (``HASH`` from the text),
    written once, through a temporary name."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = cache_dir() / f"{stem}_{digest}.urdf"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path
