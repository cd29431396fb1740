"""Off-screen animation of a run with pyvista (GIF or MP4): a picture in which motion shows.

A frame holds

* the body, a tube coloured by its curvature ``Ω_b`` (docs/theory/rod.md#theory-darboux), with a dark
  dot on the head (``s = L``), so that the viewer sees which way it crawls;
* the centre of mass's path: the whole run in grey, the part up to now in black;
* the environment (:func:`draw_environment`): the ground plane ``z = 0`` under a
  square grid of a stated spacing (a reference grid alone when the scene has no
  ground);
* the time in forcing periods ``t/T`` (and in seconds for SI scenes).

Planar motion is seen from above, to scale (parallel projection); 3D motion
obliquely. Two cameras (:data:`CAMERAS`): ``follow`` keeps the centre of mass in
the middle at a fixed scale, so the grid slides under the body; ``path`` frames
the whole run once and stays fixed. A body thinner than about 2.5 pixels is
drawn at 2.5 pixels, so that it stays visible in a long run's path view.

Speed: one plotter renders every frame; a frame moves the body's points in
place (the tube is refiltered with the same topology), extends the trail,
changes the text and renders. GIF frames are mapped to one fixed palette
without dithering, so a pixel that did not change keeps its colour exactly and
the GIF stores only the rectangle that changed (``benchmarks/bench_animate.py``).

The rendering runs in a fresh interpreter (``python -m fem_rod.viz.animate``):
VTK's text rendering aborts with ``std::bad_alloc`` in a process that has
loaded DOLFINx's libraries, e.g. after a FEM run in the same Python session.
(A multiprocessing "spawn" worker would re-import the caller's ``__main__``,
which an unguarded user script cannot afford.)
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fem_rod.observables.gait import bending_curvature, centre_of_mass
from fem_rod.scene.loader import scene_from_toml_text
from fem_rod.scene.model import Scene
from fem_rod.scene.text import scene_to_toml
from fem_rod.trajectory import Trajectory
from fem_rod.viz.labels import length_label, length_unit, time_label

CAMERAS = ("follow", "path")
WINDOW_SIZE = (800, 600)
MIN_RADIUS_PIXELS = 2.5
HEAD_DOT = 1.4           # radius of the dot on the head, in tube radii
FREE_WIDTH = 0.85        # the part of the picture's width left of the colour bar
MULTI_SAMPLES = 0        # no anti-aliasing: with software OpenGL (no GPU) 4x MSAA doubles the time per frame
DRAWN_FIELDS = ("r", "tangent", "normal", "Omega")      # what a frame needs (positions, curvature)
VIEW_DIRECTION_3D = np.array([0.6, -1.0, 0.8])       # oblique, from the front right and above
COLOURS = {"background": (255, 255, 255), "ground": (238, 232, 218), "grid": (190, 180, 160),
           "path": (150, 150, 150), "trail": (0, 0, 0), "head": (35, 35, 35), "text": (0, 0, 0),
           "ground_high": (205, 185, 140),   # the highest friction of a friction map (docs/environment.md)
           "obstacle": (120, 130, 150),
           "contour": (150, 120, 70)}        # the terrain's height contours (docs/environment.md §2)
TERRAIN_CONTOURS = 8     # height levels drawn over a terrain
CMAP = "coolwarm"


def animate(traj: Trajectory, scene: Scene, path: str | Path, frames: int = 120, fps: int = 20,
            window_size: tuple[int, int] = WINDOW_SIZE, camera: str = "follow", title: str | None = None) -> Path:
    """Write ``path`` (``.gif`` or ``.mp4``) with ``frames`` frames evenly spread over the run
    (fewer if the run has fewer samples); ``camera`` is one of :data:`CAMERAS`."""
    return start_animation(traj, scene, path, frames, fps, window_size, camera, title).wait()


class Rendering:
    """An animation that a fresh interpreter is rendering (:func:`start_animation`)."""

    def __init__(self, process: subprocess.Popen, path: Path, scratch: tempfile.TemporaryDirectory):
        self.path, self._process, self._scratch = path, process, scratch

    def wait(self) -> Path:
        """The animation's path, once written; raises ``RuntimeError`` if rendering failed."""
        try:
            code = self._process.wait()
            errors = (Path(self._scratch.name) / "stderr.txt").read_text()
        finally:
            self._scratch.cleanup()
        if code != 0:
            raise RuntimeError(f"rendering {self.path} failed (exit {code}): {errors.strip()[-2000:]}")
        return self.path


def start_animation(traj: Trajectory, scene: Scene, path: str | Path, frames: int = 120, fps: int = 20,
                    window_size: tuple[int, int] = WINDOW_SIZE, camera: str = "follow",
                    title: str | None = None) -> Rendering:
    """Start rendering :func:`animate`'s file in the background; ``.wait()`` on the result."""
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation file {path} must end in .gif or .mp4")
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, not {camera!r}")
    options = {"frames": frames, "fps": fps, "window_size": list(window_size), "camera": camera,
               "title": title if title is not None else scene.name}
    scratch = tempfile.TemporaryDirectory()
    data = Path(scratch.name) / "frames.npz"   # what the renderer draws, for its eyes only
    np.savez(data, s=traj.s, t=traj.t, scene=np.array(scene_to_toml(scene)),
             **{name: traj[name] for name in DRAWN_FIELDS})
    command = [sys.executable, "-m", "fem_rod.viz.animate", str(data), str(path), json.dumps(options)]
    with open(Path(scratch.name) / "stderr.txt", "w") as errors:
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=errors)
    return Rendering(process, path, scratch)


def frame_indices(t: np.ndarray, frames: int) -> np.ndarray:
    """Indices of the samples nearest to ``frames`` evenly spaced times from ``t[0]`` to ``t[-1]``."""
    targets = np.linspace(t[0], t[-1], max(1, frames))
    return np.unique(np.abs(t[None, :] - targets[:, None]).argmin(axis=1))


def grid_step(span: float) -> float:
    """A round spacing (1, 2 or 5 × 10^k) that puts about six grid lines across ``span``."""
    raw = span / 6.0
    decade = 10.0 ** np.floor(np.log10(raw))
    return float(decade * min((1.0, 2.0, 5.0, 10.0), key=lambda m: abs(np.log(m * decade / raw))))


def thinned(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of a subsequence of ``points`` (n, 3), the first included, about ``spacing`` apart."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    return np.unique(np.searchsorted(arc, np.arange(0.0, arc[-1] + spacing, spacing)).clip(0, len(points) - 1))


@dataclass
class TopView:
    """A parallel projection from above: ``centre`` (x, y) at the middle of the picture,
    ``half_height`` world units from the middle to the top edge."""

    centre: np.ndarray
    half_height: float
    window_size: tuple[int, int]

    @property
    def aspect(self) -> float:
        return self.window_size[0] / self.window_size[1]

    @property
    def pixel_size(self) -> float:
        return 2.0 * self.half_height / self.window_size[1]

    def pixels(self, xy: np.ndarray) -> np.ndarray:
        """Pixel (column, row) of world points ``xy`` (..., 2); row 0 is the top of the picture."""
        xy = np.asarray(xy)[..., :2] - self.centre
        return np.stack([0.5 * self.window_size[0] + xy[..., 0] / self.pixel_size,
                         0.5 * self.window_size[1] - xy[..., 1] / self.pixel_size], axis=-1)


def path_view(positions: np.ndarray, window_size: tuple[int, int], margin: float = 0.08) -> TopView:
    """The fixed top view that frames every position of the run (``path`` camera) in the part of
    the picture left of the colour bar (:data:`FREE_WIDTH`)."""
    lo, hi = positions[..., :2].min(axis=(0, 1)), positions[..., :2].max(axis=(0, 1))
    size = (hi - lo) * (1.0 + 2.0 * margin) + 1e-9
    aspect = window_size[0] / window_size[1]
    half_height = 0.5 * float(max(size[0] / (aspect * FREE_WIDTH), size[1], 1e-3))
    centre = 0.5 * (lo + hi) + np.array([(1.0 - FREE_WIDTH) * aspect * half_height, 0.0])
    return TopView(centre, half_height, tuple(window_size))


def drawn_radius(scene: Scene, pixel_size: float) -> float:
    """The tube's radius in a top view: the body's, but at least :data:`MIN_RADIUS_PIXELS` pixels."""
    return max(scene.body.radius, MIN_RADIUS_PIXELS * pixel_size)


def follow_view(centre: np.ndarray, body_length: float, window_size: tuple[int, int]) -> TopView:
    """A top view centred on ``centre``, 1.7 body lengths wide (``follow`` camera)."""
    aspect = window_size[0] / window_size[1]
    return TopView(np.asarray(centre)[:2], 0.85 * body_length / aspect, tuple(window_size))


def terrain_contours(surface):
    """The height contours (:data:`TERRAIN_CONTOURS` levels) of a ground surface of
    :func:`fem_rod.viz.environment.ground_surface`, as lines on it; None on a flat ground."""
    height = surface.point_data["height"]
    if np.ptp(height) <= 1e-12 * max(1.0, float(np.abs(height).max())):
        return None
    levels = np.linspace(height.min(), height.max(), TERRAIN_CONTOURS + 2)[1:-1]
    lines = surface.contour(isosurfaces=levels, scalars="height")
    return lines if lines.n_points > 0 else None


def draw_environment(plotter, scene: Scene, bounds: np.ndarray, step: float, z: float) -> None:
    """Draw what surrounds the body in ``scene`` over ``bounds`` ((x0, y0), (x1, y1)), at height ``z``.

    Today that is a square grid of spacing ``step`` at height ``z`` and, when the
    scene has ground, the ground plane under it (docs/theory/environment.md#theory-env-default: the plane that
    carries the weight; a little lower than the grid, so that the grid shows).
    Without ground the grid alone gives the reference. A terrain or a friction map
    (docs/environment.md) replaces the plane by the ground shaded from the ground's
    colour (lowest κ2) to ``ground_high`` (highest); a terrain gets its height contours
    (:func:`terrain_contours`) and, on uniform friction, the shading by its height; obstacles belong here too.
    """
    import pyvista as pv

    (x0, y0), (x1, y1) = np.floor(bounds[0] / step) * step, np.ceil(bounds[1] / step) * step
    from fem_rod.viz.environment import ground_surface, varies

    if varies(scene):   # terrain and friction maps (docs/environment.md): the ground shaded by κ2
        surface = ground_surface(scene, ((x0, y0), (x1, y1)), 0.25 * step)
        surface.points[:, 2] += z - 0.05 * step
        kappa2 = surface.point_data["kappa2"]
        low, high = float(kappa2.min()), float(kappa2.max())
        weight = (kappa2 - low) / (high - low) if high > low else np.zeros_like(kappa2)
        contours = terrain_contours(surface)
        if high <= low and contours is not None:   # a terrain on uniform friction: shaded by its height
            height = surface.point_data["height"]
            weight = (height - height.min()) / np.ptp(height)
        colours = np.array(COLOURS["ground"]) + weight[:, None] * (np.array(COLOURS["ground_high"]) -
                                                                   np.array(COLOURS["ground"]))
        surface.point_data["colour"] = np.round(colours).astype(np.uint8)
        plotter.add_mesh(surface, scalars="colour", rgb=True, lighting=False)
        if contours is not None:
            plotter.add_mesh(contours.translate((0.0, 0.0, 0.01 * step), inplace=False), color=COLOURS["contour"],
                             line_width=2, lighting=False)
    elif scene.ground is not None:
        plane = pv.Plane(center=(0.5 * (x0 + x1), 0.5 * (y0 + y1), z - 0.05 * step), direction=(0, 0, 1),
                         i_size=x1 - x0, j_size=y1 - y0)
        plotter.add_mesh(plane, color=COLOURS["ground"], lighting=False)
    xs = np.arange(x0, x1 + 0.5 * step, step)
    ys = np.arange(y0, y1 + 0.5 * step, step)
    ends = [((x, y0), (x, y1)) for x in xs] + [((x0, y), (x1, y)) for y in ys]
    points = np.array([(*p, z) for segment in ends for p in segment])
    lines = np.column_stack([np.full(len(ends), 2), 2 * np.arange(len(ends)), 2 * np.arange(len(ends)) + 1])
    plotter.add_mesh(pv.PolyData(points, lines=lines.ravel()), color=COLOURS["grid"], line_width=1, lighting=False)
    from fem_rod.viz.obstacles import obstacle_mesh

    obstacles = obstacle_mesh(scene, np.array([[x0, y0], [x1, y1]]), height=step)   # docs/obstacles.md §8
    if obstacles is not None:
        plotter.add_mesh(obstacles.translate((0.0, 0.0, z - 0.05 * step), inplace=False), color=COLOURS["obstacle"])


@dataclass
class RenderStats:
    """Where the time of one rendering went (``benchmarks/bench_animate.py``)."""

    setup_s: float = 0.0
    frame_s: list[float] = field(default_factory=list)   # per frame: update, render, encode
    write_s: float = 0.0                                  # closing the file (the GIF is written then)


@dataclass
class Layout:
    """Where things go: the top views of a planar run (one per sample) or the 3D box, the tube's
    drawn radius, the grid's spacing and extent, the height of the ground."""

    planar: bool
    views: list[TopView]
    radius: float
    step: float
    bounds: np.ndarray            # (x0, y0), (x1, y1) of the grid
    z_ground: float
    box: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.zeros(3))   # 3D: the run's lowest and highest corner

    @property
    def extent(self) -> float:
        return float(np.max(self.box[1] - self.box[0]))


def layout(traj: Trajectory, scene: Scene, window_size: tuple[int, int], camera: str) -> Layout:
    r = traj["r"]
    body_length = float(traj.s[-1] - traj.s[0])
    if float(np.ptp(r[..., 2])) <= 1e-6 * body_length:            # planar: from above
        views = ([path_view(r, window_size)] * len(traj.t) if camera == "path"
                 else [follow_view(c, body_length, window_size) for c in centre_of_mass(traj)])
        radius = drawn_radius(scene, min(v.pixel_size for v in views))
        reach = np.array([views[0].half_height * views[0].aspect, views[0].half_height])
        bounds = np.array([r[..., :2].min(axis=(0, 1)) - reach, r[..., :2].max(axis=(0, 1)) + reach])
        return Layout(True, views, radius, grid_step(2.0 * views[0].half_height), bounds, -1.5 * radius)
    lo, hi = r.min(axis=(0, 1)) - 0.1 * body_length, r.max(axis=(0, 1)) + 0.1 * body_length
    extent = float(np.max(hi - lo))
    radius = max(scene.body.radius, 2e-3 * extent)
    bounds = np.array([lo[:2] - extent, hi[:2] + extent])
    return Layout(False, [], radius, grid_step(extent), bounds, float(lo[2] + 0.1 * body_length) - 1.5 * radius,
                  (lo, hi))


def render_movie(traj: Trajectory, scene: Scene, path: str | Path, frames: int = 120, fps: int = 20,
                 window_size: tuple[int, int] = WINDOW_SIZE, camera: str = "follow",
                 title: str = "") -> RenderStats:
    """Render in this process (it must not have loaded DOLFINx; :func:`animate` makes sure)."""
    import pyvista as pv

    started = time.perf_counter()
    stats = RenderStats()
    path = Path(path)
    r = traj["r"]
    rc = centre_of_mass(traj)
    body_length = float(traj.s[-1] - traj.s[0])
    metres, unit = length_unit(scene)
    curvature = bending_curvature(traj) / metres                  # 1/L, or 1/m for SI scenes
    limit = float(np.max(np.abs(curvature))) or 1.0
    where = layout(traj, scene, window_size, camera)
    planar, radius = where.planar, where.radius

    plotter = pv.Plotter(off_screen=True, window_size=list(window_size), lighting="none")
    plotter.add_light(pv.Light(light_type="headlight"))     # white: shades are multiples of the colours
    plotter.enable_anti_aliasing("msaa", multi_samples=MULTI_SAMPLES)
    plotter.set_background(np.array(COLOURS["background"]) / 255)
    draw_environment(plotter, scene, where.bounds, where.step, where.z_ground)
    if planar:   # the paths lie on the grid, under the body, which hides them where it lies on them
        rc = rc.copy()
        rc[:, 2] = where.z_ground + 0.2 * radius
    # points a few pixels apart: VTK draws wide lines of pixel-long segments with gaps
    kept = thinned(rc, 3.0 * min(v.pixel_size for v in where.views) if planar else 3e-3 * where.extent)
    plotter.add_mesh(pv.lines_from_points(rc[kept]), color=COLOURS["path"], line_width=1, lighting=False)
    trail = pv.lines_from_points(rc[:2])
    plotter.add_mesh(trail, color=COLOURS["trail"], line_width=2, lighting=False)
    centreline = pv.lines_from_points(r[0])
    centreline.point_data["curvature"] = curvature[0]
    body = centreline.tube(radius=radius, n_sides=16)
    plotter.add_mesh(body, scalars="curvature", cmap=CMAP, clim=[-limit, limit], ambient=0.3, diffuse=0.7,
                     specular=0.0,
                     scalar_bar_args=dict(title=f"curvature (1/{unit})", vertical=True, position_x=0.88,
                                          position_y=0.3, height=0.45, width=0.05, fmt="%.2g",
                                          color=np.array(COLOURS["text"]) / 255))
    sphere = pv.Sphere(radius=HEAD_DOT * radius, theta_resolution=12, phi_resolution=12)
    sphere_points = sphere.points.copy()
    plotter.add_mesh(sphere, color=np.array(COLOURS["head"]) / 255, lighting=False)
    clock = plotter.add_text(" ", position="upper_left", font_size=11, color=np.array(COLOURS["text"]) / 255)
    plotter.add_text(f"grid {length_label(where.step, scene)}   black: centre of mass   dot: head",
                     position="lower_left", font_size=8, color=np.array(COLOURS["text"]) / 255)
    if not planar:
        centre = 0.5 * (where.box[0] + where.box[1])
        plotter.camera_position = [tuple(centre + 1.6 * where.extent * VIEW_DIRECTION_3D), tuple(centre), (0, 0, 1)]
    else:
        plotter.camera.parallel_projection = True
    plotter.show(auto_close=False)
    writer = _open_writer(path, fps)
    stats.setup_s = time.perf_counter() - started

    for index in frame_indices(traj.t, frames):
        tick = time.perf_counter()
        centreline.points = r[index]
        centreline.point_data["curvature"] = curvature[index]
        body.copy_from(centreline.tube(radius=radius, n_sides=16))
        sphere.points = sphere_points + r[index, -1]
        past = kept[(kept > 0) & (kept < index)]
        trail.copy_from(pv.lines_from_points(np.vstack([rc[:1], rc[past], rc[index:index + 1]])))
        clock.SetText(2, f"{title}   {time_label(traj.t[index], scene)}".strip())
        if planar:
            view = where.views[index]
            plotter.camera.focal_point = (*view.centre, 0.0)
            plotter.camera.position = (*view.centre, 10.0 * body_length)
            plotter.camera.up = (0.0, 1.0, 0.0)
            plotter.camera.parallel_scale = view.half_height
        elif camera == "follow":
            plotter.camera.focal_point = tuple(rc[index])
            plotter.camera.position = tuple(rc[index] + 2.0 * body_length * VIEW_DIRECTION_3D)
        plotter.render()
        writer.append(plotter.image)
        stats.frame_s.append(time.perf_counter() - tick)
    tick = time.perf_counter()
    writer.close()
    plotter.close()
    stats.write_s = time.perf_counter() - tick
    return stats


class _GifWriter:
    """Frames mapped to one fixed palette (no dithering), written when closed.

    The palette: the picture's fixed colours, greys, and the colour map at eight
    shades (the tube is lit by one white headlight, ambient 0.3). A fixed palette keeps unchanged pixels identical from
    frame to frame, which a per-frame palette does not.
    """

    def __init__(self, path: Path, fps: int):
        import matplotlib
        from PIL import Image

        levels = matplotlib.colormaps[CMAP](np.linspace(0.0, 1.0, 28))[:, :3]
        shades = [levels * brightness for brightness in np.linspace(0.3, 1.0, 8)]   # ambient 0.3 + diffuse
        # A GIF palette holds 256 colours: the greys take what the fixed colours and the shades leave.
        greys = np.repeat(np.linspace(0.0, 1.0, 256 - len(COLOURS) - 8 * len(levels))[:, None], 3, axis=1)
        colours = np.vstack([np.array(list(COLOURS.values())) / 255, greys, *shades])
        palette = np.round(255 * colours).astype(np.uint8).ravel()
        self._palette = Image.new("P", (1, 1))
        self._palette.putpalette(np.pad(palette, (0, 768 - palette.size), mode="edge").tolist())
        self._path, self._duration_ms, self._frames = path, 1000.0 / fps, []

    def append(self, rgb: np.ndarray) -> None:
        from PIL import Image

        self._frames.append(Image.fromarray(np.ascontiguousarray(rgb[..., :3]))
                            .quantize(palette=self._palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        first, *rest = self._frames
        first.save(self._path, save_all=True, append_images=rest, duration=self._duration_ms, loop=0)


def _open_writer(path: Path, fps: int):
    if path.suffix == ".gif":
        return _GifWriter(path, fps)
    return _MovieWriter(path, fps)


class _MovieWriter:
    """MP4 frames through imageio-ffmpeg, appended as they come."""

    def __init__(self, path: Path, fps: int):
        import imageio.v2 as imageio

        # blocks of 8 pixels: 800 × 600 then needs no resize
        self._writer = imageio.get_writer(path, fps=fps, macro_block_size=8)

    def append(self, rgb: np.ndarray) -> None:
        self._writer.append_data(np.ascontiguousarray(rgb[..., :3]))

    def close(self) -> None:
        self._writer.close()


if __name__ == "__main__":   # the renderer of start_animation
    with np.load(sys.argv[1], allow_pickle=False) as stored:
        stored_scene = scene_from_toml_text(str(stored["scene"]))
        stored_traj = Trajectory(stored["s"], stored["t"], {name: stored[name] for name in DRAWN_FIELDS})
    given = json.loads(sys.argv[3])
    render_movie(stored_traj, stored_scene, sys.argv[2], frames=given["frames"], fps=given["fps"],
                 window_size=tuple(given["window_size"]), camera=given["camera"], title=given["title"])
