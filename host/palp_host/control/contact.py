"""Contact detection: the wrench-axis line of seed 1's Eq. 9 intersected with the tissue surface.

With the contact force f = f_t (Eq. 6) and the moment τ = R × f about the hand origin (Eq. 8),
the contact point lies on the line R(λ) = (f_t × τ)/|f_t|² + λ f_t/|f_t| (Eq. 9). Everything here
works in the PLATFORM frame (the tissue model moves with the platform): the caller rotates the
world-axis force and torque by the FK pose first (:func:`to_platform_frame`).

Which intersection: the operator pushes INTO the surface, so the line's direction d = f/|f|
points inward at the contact; the contact is the *entry* point, where the line crosses the
surface against its outward normal (d·n < 0), taking the first such crossing coming from outside
(smallest λ). Seed 1's Eq. 11 takes the root λ = +√(r² − |R₁|²) because its f is the reaction
(the platform's force on the finger); with our sign (the operator's force, docs/ARCHITECTURE.md)
the same point is λ = −√(r² − |R₁|²).

Below a force threshold the line is meaningless (Eq. 9 divides by |f|²), so there is no contact;
hysteresis (on/off thresholds) keeps noise from chattering the contact state.

Surfaces: :class:`SphereSurface` (Eq. 10–11, analytic) and :class:`MeshSurface` (any triangle
mesh; Embree BVH through embreex, ~5 µs a query from 5k to 100k faces, see
benchmarks/bench_host.py). :func:`every_polygon_intersect` is seed 2's method, vectorised
Möller–Trumbore over all triangles: the test oracle and the benchmark's baseline.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from palp_common.config import require_range
from palp_host.control.lowpass import FirstOrderLowPass


@dataclass(frozen=True)
class ContactConfig:
    """Force thresholds (N) on |f_t| for contact on / off (hysteresis: off < on).

    line_filter_time_constant_s: first-order low-pass on the wrench (f, τ) that Eq. 9's line is
    drawn from (0 = none); the thresholds and the reported force stay unfiltered. A common linear
    filter of f and τ = r × f leaves the line of a fixed contact point r where it is (both scale
    alike), so the filter takes noise out of the point without biasing it; it lags only a point
    that moves (20 ms at a 10 mm/s slide: 0.2 mm). The noise is what dominates the sensorless
    point error: on seed 2 Fig. 7's calibrated unit the observer's pressure noise and speed
    quantization move the line by 1.25 mm p99 at 1.2 N (0.24 mm with the plant's noiseless
    forces); 20 ms took it to 0.89 mm in a replay of the log.
    """

    on_threshold_n: float = 0.3
    off_threshold_n: float = 0.15
    line_filter_time_constant_s: float = 0.02

    def validate(self, where: str) -> None:
        require_range(where, "on_threshold_n", self.on_threshold_n, 1e-6, 100.0)
        require_range(where, "off_threshold_n", self.off_threshold_n, 0.0, self.on_threshold_n)
        require_range(where, "line_filter_time_constant_s", self.line_filter_time_constant_s, 0.0, 1.0)


@dataclass(frozen=True)
class Contact:
    """A detected contact, all in the platform frame.

    point_mm: contact point (3,) mm; normal: outward unit surface normal (3,) there;
    face: mesh face index, or None for an analytic surface; force_n: operator's force (3,) N.
    """

    point_mm: np.ndarray
    normal: np.ndarray
    face: int | None
    force_n: np.ndarray


def to_platform_frame(R: np.ndarray, f_world: np.ndarray, tau_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-axis force (N) and torque about the hand origin (N·mm) → platform axes (same origin)."""
    return R.T @ f_world, R.T @ tau_world


def wrench_line(f, tau) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 9: (foot (f × τ)/|f|² (3,) mm, unit direction f/|f| (3,)). Raises ValueError if f = 0."""
    fx, fy, fz = (float(v) for v in f)
    tx, ty, tz = (float(v) for v in tau)
    n2 = fx * fx + fy * fy + fz * fz
    if not n2 > 0.0:
        raise ValueError("wrench line: the force is zero (or not finite); Eq. 9 has no line")
    n = math.sqrt(n2)
    foot = np.array([(fy * tz - fz * ty) / n2, (fz * tx - fx * tz) / n2, (fx * ty - fy * tx) / n2])
    return foot, np.array([fx / n, fy / n, fz / n])


# --------------------------------------------------------------------------- analytic sphere


class SphereSurface:
    """Sphere |R − c| = r (Eq. 10; seed 1's shell has c = 0). ``upper_only`` keeps z ≥ c_z (a shell
    open at the bottom): an entry through the missing half is no contact."""

    def __init__(self, radius_mm: float, centre_mm=(0.0, 0.0, 0.0), *, upper_only: bool = False):
        if not radius_mm > 0.0:
            raise ValueError(f"sphere radius must be > 0 mm, got {radius_mm!r}")
        self.radius_mm = float(radius_mm)
        self.centre_mm = np.asarray(centre_mm, dtype=float)
        self.upper_only = upper_only

    def intersect(self, foot: np.ndarray, direction: np.ndarray):
        """Entry point of the line foot + λ·direction (unit): (point, normal, None) or None."""
        q = foot - self.centre_mm
        dq = float(direction @ q)
        disc = dq * dq - float(q @ q) + self.radius_mm**2
        if disc < 0.0:
            return None
        lam = -dq - math.sqrt(disc)  # entry: the smaller root
        point = foot + lam * direction
        normal = (point - self.centre_mm) / self.radius_mm
        if self.upper_only and point[2] < self.centre_mm[2]:
            return None
        return point, normal, None


# --------------------------------------------------------------------------- meshes


def every_polygon_intersect(triangles: np.ndarray, foot: np.ndarray, direction: np.ndarray,
                            face_normals: np.ndarray | None = None, eps: float = 1e-12):
    """Seed 2's method: test the line against every triangle (vectorised Möller–Trumbore).

    triangles (m, 3, 3) mm. Returns the entry hit (point (3,), outward normal (3,), face) —
    smallest λ among crossings with d·n < 0 — or None. Normals from the winding unless given.
    """
    v0 = triangles[:, 0]
    e1 = triangles[:, 1] - v0
    e2 = triangles[:, 2] - v0
    d = direction
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > eps
    inv = np.zeros_like(det)
    inv[ok] = 1.0 / det[ok]
    s = foot - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    qv = np.cross(s, e1)
    v = (qv @ d) * inv
    lam = np.einsum("ij,ij->i", e2, qv) * inv
    normals = np.cross(e1, e2) if face_normals is None else face_normals
    facing = normals @ d < 0.0
    # a little slack on the barycentric bounds so a line through a shared edge or vertex cannot
    # slip between its triangles through rounding (it then hits both; the smallest λ wins)
    slack = 1e-9
    hit = ok & (u >= -slack) & (v >= -slack) & (u + v <= 1.0 + slack) & facing
    if not hit.any():
        return None
    idx = np.flatnonzero(hit)
    k = int(idx[np.argmin(lam[idx])])
    n = normals[k] / np.linalg.norm(normals[k])
    return foot + lam[k] * d, n, k


class MeshSurface:
    """A triangle mesh (platform frame, mm) queried through an Embree BVH (embreex).

    Embree works in float32; vertices are centred before conversion and each hit is refined in
    float64 on its triangle's plane, so points agree with :func:`every_polygon_intersect` to
    ~1e-9 mm. If embreex is missing the query falls back to testing every polygon, with a
    loud warning: trimesh's rtree fallback costs 1–135 ms a ray, useless at 1 kHz.
    """

    MAX_HOPS = 16  # crossings skipped while looking for the first front-facing one

    def __init__(self, mesh, *, engine: str = "embree"):
        self.mesh = mesh
        self.vertices = np.asarray(mesh.vertices, dtype=float)
        self.faces = np.asarray(mesh.faces, dtype=np.int64)
        self.triangles = self.vertices[self.faces]
        normals = np.cross(self.triangles[:, 1] - self.triangles[:, 0], self.triangles[:, 2] - self.triangles[:, 0])
        lengths = np.linalg.norm(normals, axis=1)
        lengths[lengths == 0.0] = 1.0
        self.face_normals = normals / lengths[:, None]
        self.plane_offsets = np.einsum("ij,ij->i", self.face_normals, self.triangles[:, 0])
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        self.centre = (lo + hi) / 2.0
        self.bound_radius = float(np.linalg.norm(hi - lo) / 2.0)
        self.engine = "every-polygon"
        self._scene = None
        if engine == "embree":
            try:
                from embreex import rtcore_scene
                from embreex.mesh_construction import TriangleMesh
            except ImportError:
                warnings.warn(
                    "embreex is not installed: contact queries test every polygon (~1-4 ms a query), "
                    "far too slow for a 1 kHz loop. `pip install embreex`.",
                    RuntimeWarning,
                    stacklevel=2,
                )
            else:
                self._scene = rtcore_scene.EmbreeScene()
                TriangleMesh(
                    scene=self._scene,
                    vertices=(self.vertices - self.centre).astype(np.float32),
                    indices=self.faces.astype(np.int32),
                )
                self.engine = "embree"
        elif engine != "every-polygon":
            raise ValueError(f"unknown mesh engine {engine!r}; use 'embree' or 'every-polygon'")
        self._centre_xyz = tuple(float(c) for c in self.centre)
        # flat python lists: indexing one face from a list is ~10x cheaper than from an ndarray,
        # and a flat list of floats adds nothing for the cyclic GC to traverse (a list of lists would)
        self._normals_list = self.face_normals.ravel().tolist()
        self._offsets_list = self.plane_offsets.tolist()
        self._o = np.zeros((1, 3), dtype=np.float32)
        self._d = np.zeros((1, 3), dtype=np.float32)

    def intersect(self, foot: np.ndarray, direction: np.ndarray):
        """Entry point of the line foot + λ·direction (unit): (point, normal, face) or None."""
        if self._scene is None:
            return every_polygon_intersect(self.triangles, foot, direction, self.face_normals)
        # plain floats: per-call numpy overhead would cost more than the Embree query itself
        fx, fy, fz = float(foot[0]), float(foot[1]), float(foot[2])
        dx, dy, dz = float(direction[0]), float(direction[1]), float(direction[2])
        cx, cy, cz = self._centre_xyz
        # start the ray outside the mesh's bounding sphere, so every crossing lies ahead of it
        back = math.sqrt((fx - cx) ** 2 + (fy - cy) ** 2 + (fz - cz) ** 2) + self.bound_radius + 1.0
        ox, oy, oz = fx - back * dx, fy - back * dy, fz - back * dz
        o, d = self._o, self._d
        d[0, 0], d[0, 1], d[0, 2] = dx, dy, dz
        t_start = 0.0
        normals, offsets = self._normals_list, self._offsets_list
        for _ in range(self.MAX_HOPS):
            o[0, 0], o[0, 1], o[0, 2] = ox + t_start * dx - cx, oy + t_start * dy - cy, oz + t_start * dz - cz
            face = int(self._scene.run(o, d)[0])
            if face < 0:
                return None
            k = 3 * face
            nx, ny, nz = normals[k], normals[k + 1], normals[k + 2]
            nd = nx * dx + ny * dy + nz * dz
            if nd == 0.0:
                return None
            # exact float64 crossing with the hit triangle's plane: n·(o + t d) = offset
            t = (offsets[face] - (nx * ox + ny * oy + nz * oz)) / nd
            if nd < 0.0:
                return np.array([ox + t * dx, oy + t * dy, oz + t * dz]), np.array([nx, ny, nz]), face
            # a back face first (inside of an open shell): step past it and keep looking
            t_start = t + 1e-6 * (1.0 + self.bound_radius)
        return None


# --------------------------------------------------------------------------- detector


class ContactDetector:
    """Eq. 9 line ∩ surface with a force threshold and hysteresis. Keeps the on/off state and
    the line filter's state (see ContactConfig.line_filter_time_constant_s)."""

    def __init__(self, surface, cfg: ContactConfig | None = None):
        self.surface = surface
        self.cfg = cfg or ContactConfig()
        self.active = False
        self._line_filter = FirstOrderLowPass(self.cfg.line_filter_time_constant_s, "contact line filter")

    def reset(self) -> None:
        self.active = False
        self._line_filter.reset()

    def _line_wrench(self, f: np.ndarray, tau, dt_s: float | None) -> tuple[np.ndarray, np.ndarray]:
        """(f, τ) for the line: through the line filter (lowpass.FirstOrderLowPass, on [f, τ] in
        the platform frame) when a time step is given, else as they are. Called every cycle, in
        contact or not, so the filter is settled when a touch begins."""
        if dt_s is None:
            return f, np.asarray(tau, dtype=float)
        w = self._line_filter.update(np.concatenate((f, np.asarray(tau, dtype=float))), dt_s)
        return w[:3], w[3:]

    def update(self, f_platform: np.ndarray, tau_platform: np.ndarray, dt_s: float | None = None) -> Contact | None:
        """Contact for this force (N) and torque about the hand origin (N·mm), platform frame.
        dt_s: the time since the last call (s), which runs the line filter; None draws the
        line from this call's wrench alone."""
        f = np.asarray(f_platform, dtype=float)
        f_line, tau_line = self._line_wrench(f, tau_platform, dt_s)
        mag = math.sqrt(float(f @ f))
        threshold = self.cfg.off_threshold_n if self.active else self.cfg.on_threshold_n
        if not mag >= threshold or mag == 0.0:
            self.active = False
            return None
        self.active = True
        if self.surface is None:
            return None
        foot, d = wrench_line(f_line, tau_line)
        hit = self.surface.intersect(foot, d)
        if hit is None:
            return None
        point, normal, face = hit
        return Contact(point_mm=point, normal=normal, face=face, force_n=f.copy())
