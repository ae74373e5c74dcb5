"""Camera videos of exported demonstrations (``klfd export --video``):
every frame rendered with pybullet's CPU renderer (TinyRenderer,
``getCameraImage``) from the recorded joint positions, encoded to MP4 (AV1,
LeRobot's default codec) with PyAV.

The scene is the recording's world (``recorder.world.world.TeachingWorld``
built from the file's ``world_config`` fact) without beans: bean positions
are not recorded (their counts are, ``observation.beans``). The arm takes the
recorded joint positions of each frame; the goal object stands in its
recorded frame; the place skill's block follows the tool until the
recorded ``release`` and then stays where it was let go (its fall is not
simulated).

Cameras (fixed, base frame, looking at a point 0.15 m above the goal object):
``front`` faces the robot across the object from its left, ``side`` looks
from the robot's right. One MP4 per camera and episode
(``videos/<key>/chunk-000/file-<episode>.mp4``, a frame per dataset frame at
the dataset's fps): each episode starts its own file, so a viewer can
stream one episode without decoding the others (Rerun 0.41 asks for an
ffmpeg transcode to start an episode in the middle of a shared file).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from recorder.datasets.episode_frames import EpisodeFrames

CAMERAS = {
    "front": np.array([0.6, 0.3, 0.55]),
    "side": np.array([0.0, -0.75, 0.45]),
}
"""Camera name → its eye's offset from the look-at point (m, base frame; z up)."""
LOOK_HEIGHT = 0.15
FIELD_OF_VIEW_DEG = 60.0


@dataclass
class CameraVideos:
    """Renders and encodes the ``observation.images.<camera>`` features.

    ``cameras``: names from :data:`CAMERAS`; ``width``, ``height``: pixels;
    ``seconds_rendering`` / ``frames_rendered`` (filled by :meth:`write`)
    give the cost per frame."""

    cameras: tuple[str, ...] = ("front",)
    width: int = 128
    height: int = 96
    crf: int = 30
    seconds_rendering: float = 0.0
    seconds_encoding: float = 0.0
    frames_rendered: int = 0

    def __post_init__(self) -> None:
        unknown = [c for c in self.cameras if c not in CAMERAS]
        if unknown:
            raise ValueError(f"--camera: unknown {', '.join(unknown)}; expected some of {', '.join(CAMERAS)}")
        if self.width % 8 or self.height % 8 or not (16 <= self.width <= 1920 and 16 <= self.height <= 1080):
            raise ValueError(f"--video-size {self.width}x{self.height}: expected multiples of 8, 16..1920 x 16..1080")

    @property
    def keys(self) -> list[str]:
        return [f"observation.images.{camera}" for camera in self.cameras]

    @property
    def shape(self) -> tuple[int, int]:
        return self.height, self.width

    def write(self, episodes: list[EpisodeFrames], root: Path, video_path: str, fps: int) -> dict:
        """Render every frame of ``episodes`` with every camera, write one MP4
        per camera and episode under ``root`` (``video_path`` template at
        :func:`video_file`) and return LeRobot's image statistics per camera
        key (per channel, values in [0, 1], shape (3, 1, 1))."""
        sums = {key: np.zeros((3, 4)) for key in self.keys}  # per channel: min, max, sum, sum of squares
        for key in self.keys:
            sums[key][:, 0] = np.inf
            sums[key][:, 1] = -np.inf
        for number, episode in enumerate(episodes):
            for key, images in zip(self.keys, self._render(episode)):
                clock = time.perf_counter()
                chunk, file = video_file(number)
                path = root / video_path.format(video_key=key, chunk_index=chunk, file_index=file)
                path.parent.mkdir(parents=True, exist_ok=True)
                encoder = _Encoder(path, self.width, self.height, fps, self.crf)
                for image in images:
                    encoder.add(image)
                encoder.close()
                pixels = images.reshape(-1, 3).astype(np.float64) / 255.0
                s = sums[key]
                s[:, 0] = np.minimum(s[:, 0], pixels.min(axis=0))
                s[:, 1] = np.maximum(s[:, 1], pixels.max(axis=0))
                s[:, 2] += pixels.sum(axis=0)
                s[:, 3] += (pixels ** 2).sum(axis=0)
                self.seconds_encoding += time.perf_counter() - clock
        frames = sum(e.n_frames for e in episodes)
        stats = {}
        for key, s in sums.items():
            count = frames * self.width * self.height
            mean = s[:, 2] / count
            std = np.sqrt(np.maximum(s[:, 3] / count - mean ** 2, 0.0))
            stats[key] = {name: [[[float(v)]] for v in values] for name, values in
                          (("min", s[:, 0]), ("max", s[:, 1]), ("mean", mean), ("std", std))}
            stats[key]["count"] = [frames]
        return stats

    def _render(self, episode: EpisodeFrames) -> list[np.ndarray]:
        """(n, height, width, 3) uint8 per camera."""
        import pybullet as p

        from recorder.world.world import TeachingWorld
        from recorder.world.world_config import WorldConfig

        fields = {k: v for k, v in episode.world_config.items() if k in WorldConfig.__dataclass_fields__}
        config = replace(WorldConfig(**fields), n_beans=0, spoon_load=0, settle_time=0.0)
        world = TeachingWorld(config)
        try:
            c, arm = world.client, world.arm
            joints = [j for j in range(p.getNumJoints(arm, physicsClientId=c))
                      if p.getJointInfo(arm, j, physicsClientId=c)[2] == p.JOINT_REVOLUTE]
            look = np.array([episode.object_pose_base[0, 0], episode.object_pose_base[0, 1], LOOK_HEIGHT])
            aspect = self.width / self.height
            projection = p.computeProjectionMatrixFOV(FIELD_OF_VIEW_DEG, aspect, 0.05, 5.0, physicsClientId=c)
            views = [p.computeViewMatrix((look + CAMERAS[name]).tolist(), look.tolist(), [0, 0, 1],
                                         physicsClientId=c) for name in self.cameras]
            images = [np.empty((episode.n_frames, self.height, self.width, 3), dtype=np.uint8) for _ in self.cameras]
            clock = time.perf_counter()
            for k, q in enumerate(episode.joint_positions):
                for j, qj in zip(joints, q):
                    p.resetJointState(arm, j, float(qj), 0.0, physicsClientId=c)
                if world.block is not None and (episode.release_sample is None or k <= episode.release_sample):
                    position, orientation = p.getLinkState(arm, world.tool_link, computeForwardKinematics=True,
                                                           physicsClientId=c)[4:6]
                    p.resetBasePositionAndOrientation(world.block, position, orientation, physicsClientId=c)
                for view, out in zip(views, images):
                    rgba = p.getCameraImage(self.width, self.height, view, projection, renderer=p.ER_TINY_RENDERER,
                                            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=c)[2]
                    out[k] = np.reshape(rgba, (self.height, self.width, 4))[:, :, :3]
            self.seconds_rendering += time.perf_counter() - clock
            self.frames_rendered += episode.n_frames * len(self.cameras)
            return images
        finally:
            world.close()

    @property
    def milliseconds_per_frame(self) -> float:
        """Rendering time per camera image (ms)."""
        return 1e3 * self.seconds_rendering / max(self.frames_rendered, 1)


def video_file(episode: int, chunks_size: int = 1000) -> tuple[int, int]:
    """(chunk index, file index) of episode ``episode``'s video: one file per
    episode, ``chunks_size`` files per chunk."""
    return episode // chunks_size, episode % chunks_size


class _KeptScheduling:
    """The calling thread's scheduling policy, put back after the AV1 encoder
    changes it: SVT-AV1 sets its threads, the calling one included, to the
    real-time policy SCHED_FIFO where it may (as root), and every process
    started from that thread afterwards inherits it — a busy viewer or
    browser then starves the machine (``docs/datasets.md``, "Videos")."""

    def __init__(self) -> None:
        import os

        self.policy = os.sched_getscheduler(0)
        self.param = os.sched_getparam(0)

    def restore(self) -> None:
        import os

        if os.sched_getscheduler(0) != self.policy or os.sched_getparam(0) != self.param:
            os.sched_setscheduler(0, self.policy, self.param)


class _Encoder:
    """One MP4 (AV1, yuv420p) written frame by frame with PyAV; the calling
    thread keeps its scheduling policy (:class:`_KeptScheduling`)."""

    def __init__(self, path: Path, width: int, height: int, fps: int, crf: int) -> None:
        import fractions
        import os

        import av

        os.environ.setdefault("SVT_LOG", "1")  # the AV1 encoder's own messages: errors only
        self._scheduling = _KeptScheduling()

        self.container = av.open(str(path), mode="w")
        self.stream = self.container.add_stream("libsvtav1", rate=fps, options={"crf": str(crf), "g": "2",
                                                                                  "preset": "12"})
        self.stream.width, self.stream.height, self.stream.pix_fmt = width, height, "yuv420p"
        self.stream.time_base = fractions.Fraction(1, fps)
        self.count = 0

    def add(self, image: np.ndarray) -> None:
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
        frame.pts = self.count
        self.count += 1
        try:
            for packet in self.stream.encode(frame):
                self.container.mux(packet)
        finally:
            self._scheduling.restore()

    def close(self) -> None:
        try:
            for packet in self.stream.encode():
                self.container.mux(packet)
            self.container.close()
        finally:
            self._scheduling.restore()
