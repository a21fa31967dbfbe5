"""Offscreen video of a MuJoCo walk: an MP4 and a filmstrip PNG of key frames.

:func:`check_render_target` is called before any simulation: the path must
end in ``.mp4`` and lie in an existing writable folder, the MP4 writer
(``imageio`` with the ``imageio-ffmpeg`` encoder, both in the
``footplace[mujoco]`` extra) must import, and an offscreen OpenGL context
must open (``MUJOCO_GL``, default ``egl``); otherwise a
:class:`~footplace.errors.ConfigError` naming ``--render`` says why.

During the run a :class:`FrameRecorder` (attached with
:meth:`FrameRecorder.attach`) keeps walker 0's ``qpos`` every 1/fps of
simulated time (at the controller's update times, so within one control
period), with what the frame marks: the swing foot's foothold (a green
disc on the floor), the stance foot's contact point (the LIP pivot, a blue
disc) and a push while it acts (a red arrow from the base along the force, 3 mm
per newton). :func:`write_render` then replays the frames through MuJoCo's
offscreen renderer (a camera tracking the robot's base from the side,
at a distance that fits the robot), prints the time on each frame, writes
the MP4 and the filmstrip to temporary files beside their targets and
moves them into place: nothing is half-written. The renderer is always
closed.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from footplace.errors import ConfigError

__all__ = ["FrameRecorder", "check_render_target", "filmstrip_path", "write_render"]

FIELD = "--render"


def filmstrip_path(video: Path) -> Path:
    """The filmstrip PNG written next to ``video``: ``walk.mp4`` → ``walk_filmstrip.png``."""
    return video.with_name(f"{video.stem}_filmstrip.png")


_GL_CONTEXTS = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}


def _gl_context_class():
    """The GL context class ``MUJOCO_GL`` names (default ``egl``), whatever mujoco chose at import."""
    import importlib

    backend = os.environ.setdefault("MUJOCO_GL", "egl").lower()
    if backend not in _GL_CONTEXTS:
        raise ValueError(f"MUJOCO_GL={backend!r} is none of {', '.join(_GL_CONTEXTS)}")
    return importlib.import_module(_GL_CONTEXTS[backend]).GLContext


def _gl_check(value):
    """Open an offscreen context and make MuJoCo's renderer on it, or a ConfigError (``--render``).

    Whether a context *object* is made is not enough: with ``MUJOCO_GL=glfw``
    and no display GLFW only warns and gives no window (the run then failed
    at its end, in ``mjr_makeContext``); with ``osmesa`` missing, the
    half-made context printed a ``__del__`` traceback later. So the check
    turns the GL stack's warnings into errors, builds ``MjrContext`` on an
    empty model, and frees what was made.
    """
    import warnings

    try:
        import mujoco

        cls = _gl_context_class()
        context = cls.__new__(cls)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # glfw reports "no display" as a warning
            try:
                context.__init__(8, 8)
                context.make_current()
                if getattr(context, "_context", True) is None:  # glfw: no window was created
                    raise RuntimeError("no window or context was created")
                model = mujoco.MjModel.from_xml_string("<mujoco/>")
                mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100).free()
            finally:
                if not hasattr(context, "_context"):
                    context._context = None  # a half-made context: its __del__ frees nothing
                context.free()
    except Exception as exc:  # any failure of the GL stack means: no offscreen rendering here
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(
            FIELD,
            value,
            f"no OpenGL backend for offscreen rendering (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {reason}",
        ) from None


def check_render_target(value: str) -> tuple[Path, Path]:
    """The MP4 path and its filmstrip path, refused before any work if they cannot be written.

    Raises:
        ConfigError: (``--render``) not ``.mp4``, a missing or unwritable
            folder, a directory in the way, no MP4 writer, no GL backend.
    """
    path = Path(value)
    if path.suffix.lower() != ".mp4":
        raise ConfigError(FIELD, value, "must end in .mp4")
    parent = path.parent
    if not parent.is_dir():
        raise ConfigError(FIELD, value, f"folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise ConfigError(FIELD, value, f"folder {str(parent)!r} is not writable")
    strip = filmstrip_path(path)
    for target in (path, strip):
        if target.exists() and not target.is_file():
            raise ConfigError(FIELD, value, f"{str(target)!r} exists and is not a regular file")
    try:
        import imageio.v2  # noqa: F401
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise ConfigError(
            FIELD, value, "needs imageio and imageio-ffmpeg: pip install 'footplace[mujoco]'"
        ) from None
    _gl_check(value)
    return path, strip


class FrameRecorder:
    """Walker ``walker``'s ``qpos`` every ``1 / fps`` s of simulated time.

    Attributes:
        fps: frames per second of the video [1/s].
        times: ``(frames,)`` simulated time of each frame [s].
        qpos: ``(frames, nq)`` positions.
    """

    def __init__(self, fps: float = 30.0, walker: int = 0) -> None:
        if not fps > 0:
            raise ConfigError("fps", fps, "must be > 0")
        self.fps, self.walker = float(fps), int(walker)
        self._times: list[float] = []
        self._qpos: list[np.ndarray] = []
        self._marks: list[tuple] = []
        self._next = 0.0

    @classmethod
    def attach(cls, backend, fps: float = 30.0, walker: int = 0) -> FrameRecorder:
        """A recorder called by ``backend`` (a :class:`MujocoBackend`) after every controller update."""
        recorder = cls(fps, walker)
        backend.on_control = recorder
        return recorder

    def __call__(self, backend) -> None:
        t = float(backend._time.reshape(-1)[self.walker])
        if t + 1e-9 >= self._next:
            self._times.append(t)
            self._qpos.append(np.array(backend._qpos[self.walker]))
            self._marks.append(_marks(backend, self.walker, t))
            self._next += 1.0 / self.fps

    @property
    def marks(self) -> list[tuple]:
        """Per frame ``(foothold (3,) or None, pivot (3,), push force (3,) [N] or None)``, world [m]."""
        return list(self._marks)

    @property
    def times(self) -> np.ndarray:
        return np.array(self._times)

    @property
    def qpos(self) -> np.ndarray:
        return np.array(self._qpos)


def _marks(backend, walker, t):
    """What a frame marks for ``walker``: the swing foot's goal, the stance pivot, the push acting now."""
    d = backend.axes
    goal = None
    if backend._goal is not None:
        goal = np.zeros(3)
        goal[:d] = backend._goal[walker]
    pivot = np.zeros(3)
    pivot[:d] = backend.stance_foot()[walker]
    force = np.zeros(3)
    for start, end, push in backend._pushes:
        if start[walker] - 1e-12 <= t < end[walker] - 1e-12:
            force[:d] += push[walker]
    return goal, pivot, (force if force.any() else None)


def _add_marks(scene, marks, base_xpos):
    """Add the frame's markers to ``scene`` (discs on the floor, an arrow for a push)."""
    import mujoco

    goal, pivot, force = marks
    discs = [(pivot, (0.2, 0.45, 0.9, 0.8))]
    if goal is not None:
        discs.append((goal, (0.1, 0.8, 0.2, 0.8)))
    eye = np.eye(3).ravel()
    for centre, rgba in discs:
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            np.array([0.04, 0.04, 0.002]),
            centre + [0, 0, 0.002],
            eye,
            np.array(rgba, dtype=np.float32),
        )
        scene.ngeom += 1
    if force is not None and scene.ngeom < scene.maxgeom:
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_ARROW,
            np.zeros(3),
            np.zeros(3),
            eye,
            np.array([0.9, 0.1, 0.1, 1.0], np.float32),
        )
        head = base_xpos + force * 0.003  # from the base along the force
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.03, base_xpos, head)
        scene.ngeom += 1


def _frames(model, qpos, width, height, track_body, marks=None, times=None):
    """RGB frames ``(height, width, 3)`` of ``qpos`` rows, rendered offscreen; the GL context is freed."""
    import mujoco

    data = mujoco.MjData(model)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = track_body
    data.qpos[:] = qpos[0]
    mujoco.mj_forward(model, data)
    size = float(data.xpos[track_body][2]) if data.xpos[track_body][2] > 0.05 else 1.0  # the base's height
    camera.distance, camera.azimuth, camera.elevation = 2.6 * size + 0.2, 125.0, -10.0
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    gl = _gl_context_class()(width, height)
    gl.make_current()
    context = None
    try:
        scene = mujoco.MjvScene(model, maxgeom=1000)
        option, perturb = mujoco.MjvOption(), mujoco.MjvPerturb()
        context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
        viewport = mujoco.MjrRect(0, 0, width, height)
        rgb = np.empty((height, width, 3), np.uint8)
        for i, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            mujoco.mjv_updateScene(model, data, option, perturb, camera, mujoco.mjtCatBit.mjCAT_ALL, scene)
            if marks is not None:
                _add_marks(scene, marks[i], data.xpos[track_body].copy())
            mujoco.mjr_render(viewport, scene, context)
            if times is not None:
                mujoco.mjr_overlay(
                    mujoco.mjtFont.mjFONT_BIG,
                    mujoco.mjtGridPos.mjGRID_TOPLEFT,
                    viewport,
                    f"t = {times[i]:.2f} s",
                    "",
                    context,
                )
            mujoco.mjr_readPixels(rgb, None, viewport, context)
            yield np.flipud(rgb).copy()  # OpenGL's rows run bottom-up
    finally:
        if context is not None:
            context.free()
        gl.free()


def _temporary(target: Path) -> Path:
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    return Path(name)


def write_render(
    backend, recorder: FrameRecorder, video: Path, strip: Path, *, width=640, height=480, key_frames=6
) -> list[Path]:
    """Write the recorded walk as ``video`` (MP4, H.264) and ``strip`` (``key_frames`` frames side by side).

    Returns the two paths. Raises :class:`ConfigError` (``--render``) if nothing was recorded.
    """
    import imageio.v2 as imageio

    qpos = recorder.qpos
    if len(qpos) == 0:
        raise ConfigError(FIELD, str(video), "no frames were recorded")
    picks = set(np.linspace(0, len(qpos) - 1, key_frames).round().astype(int).tolist())
    chosen = []
    tmp_video, tmp_strip = _temporary(video), _temporary(strip)
    try:
        writer = imageio.get_writer(
            tmp_video, format="FFMPEG", fps=recorder.fps, codec="libx264", quality=7, macro_block_size=8
        )
        try:
            frames = _frames(
                backend.model, qpos, width, height, backend.robot.base_body, recorder.marks, recorder.times
            )
            for i, frame in enumerate(frames):
                writer.append_data(frame)
                if i in picks:
                    chosen.append(frame)
        finally:
            writer.close()
        gap = np.full((height, 4, 3), 255, np.uint8)
        tiles = [part for frame in chosen for part in (frame, gap)][:-1]
        imageio.imwrite(tmp_strip, np.concatenate(tiles, axis=1), format="PNG")
        mask = os.umask(0)
        os.umask(mask)
        for tmp in (tmp_video, tmp_strip):
            os.chmod(tmp, 0o666 & ~mask)  # mkstemp made them private
        os.replace(tmp_video, video)
        os.replace(tmp_strip, strip)
    finally:
        for tmp in (tmp_video, tmp_strip):
            if tmp.exists():
                tmp.unlink()
    return [video, strip]
