"""The kicking foot's real collision geometry, from the URDF (boxes, spheres, meshes by their convex hull).

The planner kicks with a point of the foot (the toe frame) along a normal. For that to be
what happens, the toe must lie on the foot's collision geometry and the whole foot must stay
behind the plane tangent to the ball at the toe: otherwise another part of the foot meets the
ball first, elsewhere and with another normal. This module gives

* :func:`foot_hull_points`: points whose convex hull is the foot's collision geometry,
  expressed in the kicking sole frame (box corners, mesh hull vertices, points on spheres);
* :func:`tangent_plane_points`: the subset the NLP constrains at the impact (the foot's front);
* :func:`snap_to_surface`: a point moved onto the hull's surface (the toe frame, whose
  coordinates in a robot file are rounded, onto the mesh edge it stands for);
* :func:`ball_foot_distance`: the signed distance between the ball and the foot's collision
  geometry (coal's GJK/EPA on the convex hulls), for the re-check.

Lengths in m.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["ball_foot_distance", "foot_collision_objects", "foot_hull_points", "foot_spheres", "snap_to_surface",
           "split_edges", "tangent_plane_points"]

#: A toe frame this close to the foot's collision geometry [m] is moved onto it (a robot file's
#: coordinates are rounded: Talos' toe, 0.018 m above the sole, is 6.8e-9 m off the mesh edge at
#: the float32 height 0.01800001, enough to turn the forward-resolved launch by 4e-8 rad).
SNAP_TOLERANCE = 1e-6


def foot_collision_objects(robot, frame: str) -> list:
    """Collision objects rigidly attached to ``frame``'s parent joint, with their placement in ``frame``.

    Returns:
        list of ``(geometry, M_frame_geom)`` (coal geometry, pin.SE3); empty without a collision model.
    """
    model, geom = robot.model, getattr(robot, "collision_model", None)
    if geom is None:
        return []
    fr = model.frames[model.getFrameId(frame)]
    out = []
    for obj in geom.geometryObjects:
        if obj.parentJoint == fr.parentJoint:
            out.append((obj.geometry, fr.placement.inverse() * obj.placement, obj))
    return out


def _unit_sphere(n: int = 42) -> np.ndarray:
    """``n`` nearly uniform unit vectors (Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5**0.5) * k
    r = np.sqrt(1.0 - z**2)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _points_of(geometry, obj) -> np.ndarray:
    """Points (geometry frame) whose convex hull is the geometry (spheres and capsules sampled)."""
    kind = type(geometry).__name__
    if kind == "Box":
        h = np.asarray(geometry.halfSide, float)
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    if kind == "Sphere":
        return geometry.radius * _unit_sphere()
    if kind in ("Cylinder", "Capsule"):
        r, h = geometry.radius, geometry.halfLength
        ring = np.array([[r * np.cos(a), r * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
        if kind == "Cylinder":
            return np.vstack([np.column_stack([ring, np.full(24, z)]) for z in (-h, h)])
        caps = r * _unit_sphere()
        return np.vstack([caps + [0, 0, h], caps - [0, 0, h]])
    if hasattr(geometry, "vertices"):  # meshes (BVH, already scaled by meshScale on loading) and convex shapes
        v = np.asarray(geometry.vertices(), float).reshape(-1, 3)
        from scipy.spatial import ConvexHull  # noqa: PLC0415

        return v[ConvexHull(v).vertices]
    raise ValueError(f"collision geometry {kind} is not supported for the kicking foot")


def foot_spheres(robot, frame: str) -> np.ndarray:
    """The foot's spherical collision objects: ``[centre (3) in frame, radius]`` [m]. Shape (S, 4)."""
    out = [[*M.translation, g.radius] for g, M, _ in foot_collision_objects(robot, frame)
           if type(g).__name__ == "Sphere"]
    return np.array(out, float).reshape(-1, 4)


def foot_hull_points(robot, frame: str, spheres: bool = True) -> np.ndarray:
    """Points of the foot's collision geometry (convex hull vertices) in ``frame`` [m]. Shape (M, 3).

    Spheres are sampled (42 points on each; leave them out with ``spheres=False`` and use
    :func:`foot_spheres`, exactly). Falls back to the description's kicking sole rectangle (its
    4 corners) when the robot has no collision geometry on that link.
    """
    pts = []
    for geometry, M, obj in foot_collision_objects(robot, frame):
        if not spheres and type(geometry).__name__ == "Sphere":
            continue
        local = _points_of(geometry, obj)
        pts.append((M.rotation @ local.T).T + M.translation)
    if not pts:
        return robot.description.kicking_sole.corners() if spheres or not len(foot_spheres(robot, frame)) \
            else np.zeros((0, 3))
    return np.vstack(pts)


def tangent_plane_points(points: np.ndarray, toe: np.ndarray, depth: float = np.inf,
                         max_points: int | None = None) -> np.ndarray:
    """The hull points within ``depth`` [m] behind the toe along the foot's x axis, the toe left out.
    Shape (K, 3).

    By default every point: which of them a plane tangent to the ball at the toe leaves ahead
    depends on the impact normal (a steep approach tilts the plane back over the top of the
    foot: Talos at -0.5 rad meets the ball 6 cm behind its toe). With ``max_points``, at most
    that many are kept by farthest-point sampling from the frontmost one.
    """
    toe = np.asarray(toe, float)
    if not len(points):
        return points
    keep = points[(points[:, 0] >= toe[0] - depth) & (np.linalg.norm(points - toe, axis=1) > 1e-9)]
    if max_points is None or len(keep) <= max_points:
        return keep
    chosen = [int(np.argmax(keep[:, 0]))]
    d = np.linalg.norm(keep - keep[chosen[0]], axis=1)
    while len(chosen) < max_points:
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(keep - keep[k], axis=1))
    return keep[chosen]


def _closest_on_segments(p, a, b):
    """Closest points to ``p`` on the segments ``a[i] b[i]``. Shapes (3,), (T, 3), (T, 3) -> (T, 3)."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    return a + t[:, None] * ab


def snap_to_surface(points: np.ndarray, p, tol: float = SNAP_TOLERANCE) -> np.ndarray:
    """``p`` moved onto the convex hull's surface when it is within ``tol`` [m] of it, else ``p``.

    The lowest-dimensional feature within ``tol`` wins: a hull vertex, else the nearest point of
    a hull edge, else of a face. Exact in double precision on the hull's triangles, so that a
    point meant to lie on an edge of a mesh lies on the line through the edge's vertices (the
    planner's tangency rows then hold the ball's tangent plane on that very edge).

    Args:
        points: Points whose convex hull is the body [m]. Shape (M, 3).
        p: The point [m]. Shape (3,).
        tol: Largest move [m].

    Returns:
        The snapped point [m]. Shape (3,).
    """
    from scipy.spatial import ConvexHull  # noqa: PLC0415

    p = np.asarray(p, float)
    points = np.asarray(points, float)
    if len(points) < 4:
        return p
    hull = ConvexHull(points)
    tri = points[hull.simplices]  # (T, 3, 3)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
    x = p - np.einsum("ij,ij->i", p - a, n)[:, None] * n  # projections onto the triangles' planes
    inside = np.ones(len(tri), bool)
    for u, v in ((a, b), (b, c), (c, a)):  # on the triangle's side of each of its edges
        inside &= np.einsum("ij,ij->i", np.cross(v - u, x - u), n) >= 0.0
    features = (points[hull.vertices],
                np.concatenate([_closest_on_segments(p, u, v) for u, v in ((a, b), (b, c), (c, a))]),
                x[inside])
    for cand in features:
        if len(cand):
            dist = np.linalg.norm(cand - p, axis=1)
            k = int(np.argmin(dist))
            if dist[k] <= tol:
                return cand[k].copy()
    return p


def split_edges(points: np.ndarray, toe: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Separate the points on a straight edge through the toe from the rest.

    When the toe lies on an edge of the hull (two points on opposite sides of it on one line),
    "both ends behind the tangent plane" means "the edge in the tangent plane": one equality
    ``n . (v_1 - v_2) = 0`` instead of two opposite inequalities, which would make the NLP
    degenerate.

    Returns:
        ``(others, edges)``: the points not on such an edge (K, 3) and the edge directions (E, 3).
    """
    d = points - toe
    norms = np.linalg.norm(d, axis=1)
    unit = d / norms[:, None]
    used, edges = set(), []
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            if i in used or j in used:
                continue
            if unit[i] @ unit[j] < -1.0 + tol:
                used.update((i, j))
                edges.append(points[i] - points[j])
    keep = [k for k in range(len(points)) if k not in used]
    return points[keep], np.array(edges, float).reshape(-1, 3)


def ball_foot_distance(robot, frame: str, oMf: pin.SE3, centre, radius: float) -> dict:
    """Signed distance between the ball and the foot's collision geometry (convex hulls) [m].

    Each collision object of the foot (meshes by their convex hull) against a sphere, with
    coal's GJK/EPA: negative when they overlap (penetration depth).

    Args:
        robot: The robot.
        frame: Kicking sole frame name.
        oMf: Placement of that frame in the world.
        centre: Ball centre [m]. Shape (3,).
        radius: Ball radius [m].

    Returns:
        dict with ``distance`` [m] (``inf`` without collision geometry), ``foot_point`` and
        ``ball_point`` (world, the nearest points), ``object`` (name).
    """
    import coal  # noqa: PLC0415

    best = {"distance": np.inf, "foot_point": None, "ball_point": None, "object": None}
    sphere = coal.Sphere(float(radius))
    T_ball = coal.Transform3s(np.eye(3), np.asarray(centre, float))
    for geometry, M, obj in foot_collision_objects(robot, frame):
        shape = _convex(geometry, obj)
        oMg = oMf * M
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.enable_signed_distance = True
        coal.distance(shape, coal.Transform3s(oMg.rotation, oMg.translation), sphere, T_ball, req, res)
        if res.min_distance < best["distance"]:
            best = {"distance": float(res.min_distance), "foot_point": np.array(res.getNearestPoint1()),
                    "ball_point": np.array(res.getNearestPoint2()), "object": obj.name}
    return best


def _convex(geometry, obj):
    """The geometry itself when convex, else (meshes) its convex hull as a coal Convex (built once, kept
    on the mesh)."""
    if not type(geometry).__name__.startswith("BVH"):
        return geometry
    if geometry.convex is None:
        geometry.buildConvexHull(True, "Qt")
    return geometry.convex
