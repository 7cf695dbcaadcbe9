"""Building the Coal model: meshes as BVHs and their hulls, the kinematic tree and the objects' local boxes that
the compiled pair bounds read, and GJK without warm starts (the same answer whatever came before)."""

from __future__ import annotations

import warnings

import coal
import numpy as np
import pinocchio as pin


def mesh_bvh(vertices: np.ndarray, faces: np.ndarray) -> coal.BVHModelOBBRSS:
    """The triangle mesh as a Coal BVH (exact, slower than a hull; for offline checks)."""
    bvh = coal.BVHModelOBBRSS()
    verts = coal.StdVec_Vec3s()
    verts.extend(list(np.asarray(vertices, dtype=float)))
    tris = coal.StdVec_Triangle()
    tris.extend([coal.Triangle(int(a), int(b), int(c)) for a, b, c in faces])
    bvh.beginModel(len(faces), len(vertices))
    bvh.addSubModel(verts, tris)
    bvh.endModel()
    return bvh


_REVOLUTE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def kinematic_tree(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The model's joints as :class:`tetherplan.kernels.PairBounds` reads them: (kind, parent,
    row of q) per joint, parent_T_joint placements and revolute axes."""
    rows, placements, axes = [], [], []
    for i in range(1, model.njoints):
        joint, name = model.joints[i], model.joints[i].shortname()
        if name == "JointModelFreeFlyer":
            kind, axis = 1, (0.0, 0.0, 0.0)
        elif name in _REVOLUTE_AXES or name == "JointModelRevoluteUnaligned":
            kind, axis = 0, _REVOLUTE_AXES.get(name) or tuple(np.asarray(joint.extract().axis, float))
        else:
            raise ValueError(f"collision model: joint {model.names[i]!r} is a {name}, not a revolute joint or a free flyer")
        rows.append((kind, model.parents[i] - 1, joint.idx_q))
        placements.append(model.jointPlacements[i].homogeneous)
        axes.append(axis)
    return np.array(rows, np.int64), np.ascontiguousarray(placements, float), np.array(axes, float)


def local_boxes(geom: pin.GeometryModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per object: its joint (-1: fixed in the world), its placement in that joint's frame and
    its local AABB (min and max corners, in its own frame)."""
    joints, placements, boxes = [], [], []
    for obj in geom.geometryObjects:
        obj.geometry.computeLocalAABB()
        box = obj.geometry.aabb_local
        boxes.append((np.asarray(box.min_), np.asarray(box.max_)))
        placements.append(obj.placement.homogeneous)
        joints.append(obj.parentJoint - 1)
    return np.array(joints, np.int64), np.ascontiguousarray(placements, float), np.ascontiguousarray(boxes, float)


def without_warm_start(data: pin.GeometryData) -> pin.GeometryData:
    """Every pair's GJK starts from the same guess, not from its last call's result: a verdict
    is then a function of the state alone, whatever was checked before it in the process (with
    warm starts, ~3 in 100 000 random states near contact come out differently after different
    histories)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the flag is deprecated, and still on by default
        for request in data.collisionRequests:
            request.enable_cached_gjk_guess = False
            request.gjk_initial_guess = coal.GJKInitialGuess.BoundingVolumeGuess
    return data


def hull(geometry: coal.BVHModelBase) -> coal.ConvexBase:
    geometry.buildConvexHull(True, "Qt")
    return geometry.convex


def hull_of(vertices: np.ndarray) -> coal.ConvexBase:
    points = coal.StdVec_Vec3s()
    points.extend(list(np.asarray(vertices, dtype=float)))
    return coal.Convex.convexHull(points, False, "Qt")
